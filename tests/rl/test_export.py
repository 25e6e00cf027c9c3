import pytest
import torch

from padl.checkpoint import read_checkpoint, write_checkpoint
from padl.errors import PadlError
from padl.rl.export import export_policy
from padl.rl.policy import load_policy


def test_exported_policy_acts_like_the_run(policies_dir, tmp_path):
    run = policies_dir / "location"
    export_policy(run, tmp_path / "slim", {"command": "padl train ..."})
    config, tensors, metrics = read_checkpoint(tmp_path / "slim")
    assert set(tensors) == {"policy", "obs_norm"}
    assert metrics["command"] == "padl train ..."
    assert config == read_checkpoint(run)[0]
    full, slim = load_policy(run), load_policy(tmp_path / "slim")
    assert slim.task == full.task == "location"
    obs = torch.randn(5, full.obs_norm.mean.numel())
    assert torch.equal(slim.act(obs), full.act(obs))


def test_export_refuses_a_folder_without_a_policy(tmp_path):
    write_checkpoint(tmp_path / "emb", {"model": {}}, {"clip_latents": torch.zeros(2, 3)}, {})
    with pytest.raises(PadlError, match="not a policy run"):
        export_policy(tmp_path / "emb", tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_eval_of_a_slim_export_reports_task_returns(policies_dir, tmp_path, capsys):
    import json

    from padl.cli import main

    export_policy(policies_dir / "location", tmp_path / "slim")
    args = ["eval", "task", "--episodes", "2", "--start", "standing", "--distance", "3", "3", "--threads", "1", "--json"]
    assert main([*args, "--checkpoint", str(tmp_path / "slim")]) == 0
    slim = json.loads(capsys.readouterr().out)
    assert main([*args, "--checkpoint", str(policies_dir / "location")]) == 0
    full = json.loads(capsys.readouterr().out)
    assert slim["returns"] == "task" and full["returns"] == "skill+task"
    # the same policy in the same episodes: everything but the returns agrees
    for key in ("success_rate", "mean_episode_s", "fall_rate", "mean_start_distance_m", "mean_closest_distance_m"):
        assert slim[key] == full[key], key
    assert slim["mean_start_distance_m"] == pytest.approx(3.0, abs=1e-3)
    assert slim["conditions"] == {"start": "standing", "skill_text": None, "clips": [], "distance": [3.0, 3.0],
                                  "goal": [], "mirror": "as saved"}
    assert slim["mirror"] == full["mirror"] == "off"


def test_a_slim_export_warm_starts_a_new_run(policies_dir, tmp_path, capsys):
    from padl.cli import main

    export_policy(policies_dir / "strike", tmp_path / "slim")
    full = load_policy(policies_dir / "strike")
    assert main(["train", "--task", "strike", "--out", str(tmp_path / "b"), "--samples", "8", "--num-envs", "2",
                 "--set", "ppo.horizon=4", "--set", "network.discriminator_hidden=[16]", "--init",
                 str(tmp_path / "slim"), "--json"]) == 0
    _, tensors, _ = read_checkpoint(tmp_path / "b")
    assert {"value", "discriminator"} <= set(tensors)  # fresh ones, trained a little
    # the warm-started policy's first layer came from the source (then moved by one small update)
    first = tensors["policy"]["mean.0.weight"]
    src = full.policy.state_dict()["mean.0.weight"]
    assert first.shape == src.shape and (first - src).abs().max() < 0.05


def test_an_export_with_its_critics_warm_starts_them_too(policies_dir, tmp_path, capsys):
    from padl.cli import main

    assert main(["export", str(policies_dir / "strike"), "--out", str(tmp_path / "full"), "--with-critics", "--json"]) == 0
    _, kept, _ = read_checkpoint(tmp_path / "full")
    assert set(kept) == {"policy", "obs_norm", "value", "discriminator", "disc_norm"}
    _, source, _ = read_checkpoint(policies_dir / "strike")
    capsys.readouterr()
    base = ["train", "--task", "strike", "--samples", "8", "--num-envs", "2", "--set", "ppo.horizon=4",
            "--init", str(tmp_path / "full"), "--json"]
    # a discriminator of another size cannot take the source's: one line, no run
    assert main([*base, "--out", str(tmp_path / "a")]) != 0
    assert "set network.discriminator_hidden to match" in capsys.readouterr().err
    assert not (tmp_path / "a" / "model.pt").exists()
    assert main([*base, "--out", str(tmp_path / "b"), "--set", "network.discriminator_hidden=[16]"]) == 0
    assert "start fresh" not in capsys.readouterr().err
    _, tensors, _ = read_checkpoint(tmp_path / "b")
    for net in ("value", "discriminator"):  # carried over, then moved by one small update
        for key, value in source[net].items():
            assert (tensors[net][key] - value).abs().max() < 0.05, (net, key)
    # nothing to keep them from: a slim export refused, nothing written
    export_policy(policies_dir / "strike", tmp_path / "slim")
    assert main(["export", str(tmp_path / "slim"), "--out", str(tmp_path / "again"), "--with-critics"]) != 0
    assert "padl: error:" in capsys.readouterr().err and not (tmp_path / "again").exists()


def test_an_export_can_act_through_the_mirror_and_an_evaluation_can_override_it(policies_dir, tmp_path, capsys):
    import json

    from padl.cli import main

    assert main(["export", str(policies_dir / "location"), "--out", str(tmp_path / "m"), "--mirror", "left",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mirror"] == "left"
    loaded = load_policy(tmp_path / "m")
    assert loaded.cfg.mirror.side == "left" and load_policy(policies_dir / "location").cfg.mirror.side == "off"
    args = ["eval", "task", "--checkpoint", str(tmp_path / "m"), "--episodes", "2", "--start", "standing",
            "--threads", "1", "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["mirror"] == "left"
    assert main([*args, "--mirror", "off"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["mirror"] == "off" and result["conditions"]["mirror"] == "off"


def test_export_refuses_an_unknown_mirror_side(policies_dir, tmp_path):
    with pytest.raises(PadlError, match="mirror.side"):
        export_policy(policies_dir / "location", tmp_path / "m", mirror="both")
    assert not (tmp_path / "m").exists()
