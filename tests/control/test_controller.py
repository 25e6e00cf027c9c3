import json
from pathlib import Path

import pytest
import torch

from padl.control.controller import Controller, task_goal
from padl.control.parser import CommandParser
from padl.embedding.space import SkillSpace
from padl.rl.policy import load_policy
from padl.sim import SceneConfig, SimConfig, make_simulator
from padl.sim.scene import ring_layout

OBJECTS = ["red", "green", "blue", "orange", "purple"]


@pytest.fixture(scope="module")
def controller_parts(policies_dir):
    policies = {t: load_policy(policies_dir / t) for t in ("facing", "location", "strike")}
    return policies, CommandParser(OBJECTS), SkillSpace.load()


def test_task_goal_points_at_the_chosen_object():
    scene = SceneConfig(blocks=ring_layout(OBJECTS, radius=3.0))
    with make_simulator(SimConfig(num_envs=1), scene) as sim:
        state = sim.get_state()
        for k in range(5):
            rel = state.object_pos[0, k, :2] - state.root_pos[0, :2]
            facing = task_goal("facing", state, k)[0]
            assert torch.allclose(facing, rel / rel.norm(), atol=1e-5)  # standing yaw 0: heading = world
            assert torch.allclose(task_goal("location", state, k)[0], rel, atol=1e-5)
            assert task_goal("strike", state, k).shape == (1, 15)


def test_controller_switches_policy_and_latent_mid_episode(controller_parts):
    policies, parser, space = controller_parts
    scene = SceneConfig(blocks=ring_layout(OBJECTS, radius=3.0))
    with make_simulator(SimConfig(num_envs=1, threads=1), scene) as sim:
        ctl = Controller(sim, policies, parser, space)
        ctl.set_commands("walk to the red block")
        first = ctl.step()
        assert (first.task, first.object, first.skill) == ("location", "red", "walk")
        z_walk = ctl.current()[3]
        assert torch.allclose(z_walk, space.encode_text(["walk"])[0])
        ctl.set_commands("knock over the navy block", "shield charge forward")
        second = ctl.step()
        assert (second.task, second.object, second.skill) == ("strike", "blue", "shield charge forward")
        _, _, _, z = ctl.current()
        assert not torch.allclose(z, z_walk)
        ctl.set_commands(blend=("walk", 0.5))
        z_mid = ctl.current()[3]
        assert abs(z_mid.norm().item() - 1) < 1e-5
        assert torch.allclose((z_mid @ z).clamp(max=1), (z_mid @ z_walk).clamp(max=1), atol=1e-4)  # halfway
        ctl.set_commands("look at the sky blue block")
        assert ctl.step().task == "facing"


def test_controller_uses_the_chosen_policy(controller_parts):
    policies, parser, space = controller_parts
    scene = SceneConfig(blocks=ring_layout(OBJECTS, radius=3.0))
    with make_simulator(SimConfig(num_envs=1, threads=1), scene) as sim:
        ctl = Controller(sim, policies, parser, space)
        state = sim.get_state()
        ctl.set_commands("topple the green block", "walk")
        step = ctl.step()
        from padl.character.observation import observation_indices, observe_state

        obs = torch.cat((observe_state(state, observation_indices(sim.layout)), task_goal("strike", state, 1),
                         space.encode_text(["walk"])[0][None]), dim=-1)
        assert torch.allclose(step.actions, policies["strike"].act(obs), atol=1e-5)


def test_padl_play_writes_a_video_and_a_summary(policies_dir, tmp_path, capsys):
    from padl.cli import main

    out = tmp_path / "play.mp4"
    assert main(["play", "--task-command", "go to the green block", "--skill-command", "jog", "--seconds", "0.5",
                 "--out", str(out), "--policies", str(policies_dir), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary) == {"commands", "notes", "video"} and summary["video"] == str(out.resolve())
    (only,) = summary["commands"]
    assert set(only) == {"task", "object", "skill", "success", "seconds", "skill_default"}
    assert (only["task"], only["object"], only["skill"]) == ("location", "green", "jog") and not only["skill_default"]
    assert isinstance(only["success"], bool) and only["seconds"] == pytest.approx(0.5, abs=0.04)
    assert out.stat().st_size > 1000
    script = tmp_path / "script.yaml"
    script.write_text('- {at: 0.0, task: "face the red block", skill: "walk"}\n'
                      '- {at: 0.2, task: "knock over the purple block", blend: ["run", 0.5]}\n')
    assert main(["play", "--script", str(script), "--seconds", "0.4", "--out", str(tmp_path / "s.gif"),
                 "--policies", str(policies_dir), "--json"]) == 0
    first, second = json.loads(capsys.readouterr().out)["commands"]
    assert (first["task"], first["object"], first["skill"]) == ("facing", "red", "walk")
    assert second["task"] == "strike" and second["object"] == "purple" and "run" in second["skill"]
    assert first["seconds"] == pytest.approx(0.2, abs=0.04)
    assert main(["play", "--task-command", "go to the red block", "--out", str(tmp_path / "x.mp4"),
                 "--policies", str(tmp_path / "none")]) == 2
    assert not (tmp_path / "x.mp4").exists()


def test_a_skill_command_alone_drives_the_skill_policy(policies_dir, tmp_path, capsys, monkeypatch):
    from padl.cli import main
    from padl.control.controller import Controller

    used = []
    real = Controller.first_action

    def spy(self, state=None):
        out = real(self, state)
        used.append(out[0])
        return out

    monkeypatch.setattr(Controller, "first_action", spy)
    assert main(["play", "--skill-command", "do a cartwheel", "--seconds", "0.3", "--policies", str(policies_dir),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["video"] is None  # no --out: the summary only
    (only,) = summary["commands"]
    assert (only["task"], only["object"], only["skill"]) == ("skill", None, "do a cartwheel")
    assert set(used) == {"skill"}


def test_a_script_entry_without_at_follows_once_the_command_before_succeeds(policies_dir, tmp_path, monkeypatch):
    import padl.control.play as play_module
    from padl.control.play import parse_script, play

    calls = {"n": 0}

    def done_at_step_5(task, state, k):
        calls["n"] += 1
        return task == "location" and calls["n"] >= 5

    monkeypatch.setattr(play_module, "command_done", done_at_step_5)
    script = parse_script([{"task": "go to the red block", "skill": "walk forward", "limit": 5},
                           {"task": "knock over the blue block", "limit": 0.2}])
    out = play(None, 5.0, 0, script=script, policies_dir=policies_dir, progress=False)
    first, second = out["commands"]
    assert first["task"] == "location" and first["success"] and first["seconds"] == pytest.approx(5 / 30, abs=1e-4)
    # then the strike command ran its 0.2 s limit and the script ended, long before the 5 s
    assert second["task"] == "strike" and not second["success"] and second["seconds"] == pytest.approx(0.2, abs=0.04)


@pytest.mark.parametrize("text, message", [
    ("- {at: abc, task: go to the red block}\n", "'at'"),
    ("- {at: 0, task: 5}\n", "string"),
    ("- {at: 0, task: go to the red block, blend: [walk, 2]}\n", "blend"),
    ("- {at: 5, task: go to the red block}\n- {at: 0, skill: run}\n", "comes before"),
    ("- {at: 0, task: go to the red block, limit: 0}\n", "'limit'"),
    ("- {at: 0, task: go to the red block, speed: 2}\n", "mapping of"),
    ("- {at: 0, task: go to the red block}\n- {at: 1}\n", "changes nothing"),
    ("- {at: 0, blend: [walk, 0.5]}\n", "first entry needs"),
    ("- {at: 0, task: go to the red block}\n- {at: 1, task: '!!!'}\n", "needs words"),
    ("[1, 2\n", "YAML"),
    ("[]\n", "non-empty list"),
])
def test_bad_scripts_are_refused_in_one_line(tmp_path, text, message):
    from padl.control.play import load_script
    from padl.errors import PadlError

    path = tmp_path / "script.yaml"
    path.write_text(text)
    with pytest.raises(PadlError, match=message):
        load_script(path)


def test_the_demo_script_is_valid():
    from importlib import resources

    from padl.control.play import load_script

    entries = load_script(Path(str(resources.files("padl.control") / "data" / "demo.yaml")))
    assert [e.at for e in entries] == [0.0, None, None, None] and entries[-1].task == ""


def test_a_script_runs_at_most_until_its_last_entry_ran_its_limit():
    from padl.control.play import parse_script, script_seconds

    chained = parse_script([{"task": "face red", "limit": 5}, {"task": "go to green", "limit": 8}, {"task": "", "limit": 4}])
    assert script_seconds(chained) == 17.0  # 0 + 5 + 8 + 4
    timed = parse_script([{"at": 0, "task": "face red", "limit": 5}, {"at": 2, "task": "go to green", "limit": 3},
                          {"task": "", "limit": 4}])
    assert script_seconds(timed) == 9.0  # the second starts at 2 (not 5), the third by 5 at the latest, ends by 9


def test_controller_stands_a_restarted_character_up_where_it_was(controller_parts):
    from padl.character.layout import QPOS_SIZE, default_qpos

    policies, parser, space = controller_parts
    scene = SceneConfig(blocks=ring_layout(OBJECTS, radius=3.0))
    with make_simulator(SimConfig(num_envs=1, threads=1), scene) as sim:
        qpos = torch.as_tensor(default_qpos())[None].clone()
        qpos[0, :2] = torch.tensor([1.5, -0.5], dtype=torch.float64)
        qvel = torch.zeros(1, QPOS_SIZE - 1, dtype=torch.float64)
        qvel[0, 20] = 1e11  # MuJoCo restarts this simulation in the next step
        sim.reset(torch.tensor([0]), qpos, qvel)
        ctl = Controller(sim, policies, parser, space)
        ctl.set_commands("go to the red block", "walk")
        state = ctl.step().state
        assert torch.allclose(state.root_pos[0, :2], torch.tensor([1.5, -0.5]), atol=1e-5)
        assert abs(state.root_pos[0, 2].item() - default_qpos()[2]) < 1e-5 and not state.unstable.any()


def test_shipped_task_policies_load_slim_and_drive_the_controller():
    from padl.checkpoint import read_checkpoint
    from padl.control.play import default_policies_dir, load_policies, make_controller

    root = default_policies_dir()
    policies = load_policies(root)
    assert set(policies) == {"skill", "facing", "location", "strike"}
    for task in policies:
        assert (root / task / "model.pt").stat().st_size < 1e6
        _, tensors, metrics = read_checkpoint(root / task)
        assert set(tensors) == {"policy", "obs_norm"}  # slim: padl.rl.export
        assert metrics["recipe"] == task and metrics["chain_samples"] > 1_000_000 and metrics["samples"] > 100_000
    import gc

    controller = make_controller()  # the shipped policies are the default
    # the loaded models are frozen out of the collector's sight: no 0.3 s full collections mid-command
    assert gc.get_freeze_count() > 100_000
    with controller.sim:
        controller.set_commands("knock over the blue block", "shield charge forward")
        steps = [controller.step() for _ in range(3)]
        assert {(s.task, s.object) for s in steps} == {("strike", "blue")}
        assert all(torch.isfinite(s.actions).all() for s in steps)
