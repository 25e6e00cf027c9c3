import math

import pytest
import torch

from padl.character.rotations import heading_angle
from padl.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.env.task_env import EnvConfig, TaskEnv, TrackingConfig
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.config import PPOConfig, RewardConfig, TrainConfig
from padl.rl.networks import NetworkConfig
from padl.rl.run_checkpoint import read_history
from padl.rl.trainer import Trainer, train
from padl.sim import SimConfig, make_simulator


def test_a_few_skill_iterations_write_a_loadable_checkpoint(tmp_path):
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(num_envs=4, samples=4 * 8 * 3, ppo=PPOConfig(horizon=8, epochs=2, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(64,)))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, EnvConfig(), torch.Generator().manual_seed(0))
        metrics = train(env, cfg, tmp_path / "run", progress=False)
    assert metrics["samples"] == 96 and len(metrics["history"]) == 3
    assert all(torch.isfinite(torch.tensor(r["disc_loss"])) for r in metrics["history"])
    config, tensors, saved = read_checkpoint(tmp_path / "run")
    assert config["train"]["num_envs"] == 4 and int(tensors["samples"]) == 96
    assert set(tensors) >= {"policy", "value", "discriminator", "obs_norm", "optimizer"}
    assert (tmp_path / "run" / "history.jsonl").read_text().count("\n") == 3
    assert list((tmp_path / "run" / "tensorboard").glob("events.out.tfevents.*"))  # TensorBoard logs


def test_snapshots_keep_the_checkpoint_each_time_the_run_crosses_a_multiple(tmp_path):
    from padl.rl.trainer import crossed_snapshot

    assert [s for s in range(32, 161, 32) if crossed_snapshot(s, 32, 48)] == [64, 96, 160]
    assert not any(crossed_snapshot(s, 32, 0) for s in range(32, 161, 32))
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(num_envs=4, samples=96, snapshot_samples=48, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, EnvConfig(), torch.Generator().manual_seed(0))
        train(env, cfg, tmp_path / "run", progress=False)
    snaps = sorted(p.name for p in (tmp_path / "run" / "snapshots").iterdir())
    assert snaps == ["000000064", "000000096"]  # 32 samples per iteration: 48 is crossed at 64, 96 at 96
    _, early, _ = read_checkpoint(tmp_path / "run" / "snapshots" / "000000064")
    assert int(early["samples"]) == 64 and len(read_history(tmp_path / "run" / "snapshots" / "000000064")) == 2
    final, last = read_checkpoint(tmp_path / "run")[1], read_checkpoint(tmp_path / "run" / "snapshots" / "000000096")[1]
    assert all(torch.equal(final["policy"][k], last["policy"][k]) for k in final["policy"])
    assert not all(torch.equal(final["policy"][k], early["policy"][k]) for k in final["policy"])


def test_tracking_reward_is_weighted_and_anneals(tmp_path):
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(num_envs=4, samples=4 * 8 * 3, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      tracking=TrackingConfig(weight=0.6, anneal_samples=64),
                      network=NetworkConfig(discriminator_hidden=(32,)), env=EnvConfig(rsi_prob=1.0))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, cfg.env, torch.Generator().manual_seed(0),
                       tracking=cfg.tracking)
        history = train(env, cfg, tmp_path / "run", progress=False)["history"]
    assert history[0]["track_reward"] > 0.05  # episodes start on their clip (then a random policy drifts)
    # the weight each rollout used, at 0, 32 and 64 samples: 0.6 * (1 - samples / 64), floored at 0
    assert [r["track_weight"] for r in history] == [0.6, 0.3, 0.0]


def test_alive_bonus_enters_the_returns_on_steps_that_do_not_fall():
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    returns = []
    for bonus in (0.0, 0.5):
        cfg = TrainConfig(num_envs=4, ppo=PPOConfig(horizon=8), reward=RewardConfig(alive_bonus=bonus),
                          network=NetworkConfig(discriminator_hidden=(32,)))
        with make_simulator(SimConfig(num_envs=4)) as sim:
            env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, cfg.env, torch.Generator().manual_seed(0))
            batch = Trainer(env, cfg).rollout()
        returns.append(batch["ret"].view(8, 4))
    diff = returns[1] - returns[0]  # same seeds, same rollout: only the bonus differs
    assert diff.min() >= -1e-6 and diff.max() > 0.5
    # the last step's return gains exactly the bonus unless it fell (no bootstrap difference: same values)
    assert all(abs(d) < 1e-5 or abs(d - 0.5) < 1e-5 for d in diff[-1].tolist())


def test_a_one_clip_dataset_trains_without_other_clip_negatives(tmp_path, monkeypatch):
    import padl.rl.update as update_module
    from padl.motion.dataset import Dataset

    full = load_dataset()
    walk = full.entry("walk")
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"][full.clips.index(walk)][None]
    cfg = TrainConfig(num_envs=4, samples=4 * 8 * 2, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    losses = []
    real_loss = update_module.discriminator_loss

    def recording(*args, **kwargs):
        losses.append((args[2], real_loss(*args, **kwargs)))
        return losses[-1][1]

    monkeypatch.setattr(update_module, "discriminator_loss", recording)
    monkeypatch.setattr(MotionLibrary, "other_clips", lambda *a: pytest.fail("a one-clip dataset has no other clips"))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(Dataset(full.root, [walk])), latents, cfg.env, torch.Generator().manual_seed(0))
        history = train(env, cfg, tmp_path / "run", progress=False)["history"]
    assert len(history) == 2 and len(losses) == 4  # 2 iterations x 1 epoch x 2 minibatches
    for other_logits, loss in losses:
        assert other_logits.numel() == 0 and loss.other.item() == 0.0
        # exactly the real and policy terms and the penalty: the other-clip term has no weight at all
        expected = loss.real + cfg.discriminator.w_d * loss.policy + cfg.discriminator.w_gp * loss.grad_penalty
        assert loss.total.item() == expected.item()


def test_discriminator_reward_rises_on_the_reference_motion():
    """Training the discriminator separates real clip transitions from the policy's."""
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(num_envs=4, ppo=PPOConfig(horizon=16, epochs=3, minibatches=2), network=NetworkConfig())
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, EnvConfig(), torch.Generator().manual_seed(1))
        trainer = Trainer(env, cfg)
        for _ in range(3):
            trainer.update(trainer.rollout())
        batch = trainer.rollout()
        lib = env.library
        real_s, real_s2 = lib.demo_transitions(batch["clips"], sim.control_dt, env.generator)
        with torch.no_grad():
            d = trainer.disc
            n = trainer.disc_norm
            r_real = d(n(real_s), n(real_s2), batch["z"]).mean()
            r_policy = d(n(batch["s"]), n(batch["s2"]), batch["z"]).mean()
    assert r_real > r_policy


def _trained(tmp_path, name, samples, resume=False, facing_goal=None, env_config=None):
    """A small run: the skill task on its own simulator (under `env_config`, default the
    defaults), or with `facing_goal` (a TaskConfig) the facing task under it."""
    from padl.rl.config import make_run_env

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    # the tracking reward is on, so its episode state must survive the resume too
    cfg = TrainConfig(num_envs=4, samples=samples, ppo=PPOConfig(horizon=8, epochs=2, minibatches=2),
                      tracking=TrackingConfig(weight=0.5, anneal_samples=1000),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    torch.manual_seed(123)
    if facing_goal is not None:
        cfg.task, cfg.goal, cfg.seed = "facing", facing_goal, 7
        sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    else:
        sim = make_simulator(SimConfig(num_envs=4))
        cfg.env = env_config or EnvConfig()
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, cfg.env, torch.Generator().manual_seed(7),
                       tracking=cfg.tracking)
    with sim:
        train(env, cfg, tmp_path / name, progress=False, resume=resume)
    return read_checkpoint(tmp_path / name)[1]


def test_resume_reproduces_the_uninterrupted_run(tmp_path):
    straight = _trained(tmp_path, "straight", 96)
    _trained(tmp_path, "halves", 64)
    resumed = _trained(tmp_path, "halves", 96, resume=True)
    assert int(resumed["samples"]) == 96
    for net in ("policy", "value", "discriminator"):
        for k in straight[net]:
            assert torch.equal(straight[net][k], resumed[net][k]), (net, k)


def test_resume_restores_the_facing_tasks_target_points(tmp_path):
    from padl.env.tasks.tasks import TaskConfig

    goal = TaskConfig(facing_point_prob=1.0)
    straight = _trained(tmp_path, "straight", 96, facing_goal=goal)
    half = _trained(tmp_path, "halves", 64, facing_goal=goal)
    assert half["env"]["task"]["is_point"].all() and half["env"]["task"]["point"].abs().sum() > 0  # saved with the run
    resumed = _trained(tmp_path, "halves", 96, resume=True, facing_goal=goal)
    for net in ("policy", "value"):
        for k in straight[net]:
            assert torch.equal(straight[net][k], resumed[net][k]), (net, k)
    assert torch.equal(straight["env"]["task"]["point"], resumed["env"]["task"]["point"])


def test_eval_task_json(tmp_path, capsys):
    import json

    from padl.cli import main

    _trained(tmp_path, "run", 64)
    assert main(["eval", "task", "--checkpoint", str(tmp_path / "run"), "--episodes", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"task", "episodes", "success_rate", "mean_return", "mean_episode_s", "fall_rate", "returns",
                        "seed", "conditions", "mirror"}
    assert out["task"] == "skill" and out["episodes"] == 3 and out["returns"] == "skill+task"
    assert out["mirror"] == "off"
    assert out["conditions"]["start"] == "as trained"
    assert out["success_rate"] == 1.0 - out["fall_rate"] and 0 < out["mean_episode_s"] <= 10.0


def test_eval_counts_every_environment_s_episode_once_however_long(tmp_path, monkeypatch):
    """Env 0 runs a 30-step episode while envs 1-3 end at every step: counting episodes as
    they end would fill the four slots with 1-step episodes (mean 1 step)."""
    import dataclasses

    from padl.rl.evaluate import evaluate_task

    _trained(tmp_path, "run", 64)
    real_step, count = TaskEnv.step, {"n": 0}

    def step(self, actions):
        out = real_step(self, actions)
        count["n"] += 1
        others = torch.tensor([False, True, True, True])
        return dataclasses.replace(out, terminated=others, fell=others, unstable=torch.zeros(4, dtype=torch.bool),
                                   truncated=torch.tensor([count["n"] % 30 == 0, False, False, False]))

    monkeypatch.setattr(TaskEnv, "step", step)
    out = evaluate_task(tmp_path / "run", episodes=4)
    assert out["fall_rate"] == 0.75 and out["success_rate"] == 0.25
    assert abs(out["mean_episode_s"] - (30 + 1 + 1 + 1) / 4 / 30) < 1e-6




@pytest.mark.parametrize("task, target", [("location", 0.15), ("strike", 0.3)])
def test_the_task_weight_controller_steps_toward_the_tasks_target(task, target):
    import math

    from padl.rl.config import make_run_env

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    # a small gain from lambda = 1: the steps stay well inside the clamp [0.5, 3]
    cfg = TrainConfig(task=task, num_envs=4, samples=32, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      reward=RewardConfig(task_weight_init=1.0, task_weight_gain=0.1),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim:
        trainer = Trainer(env, cfg)
        weights = [trainer.task_weight]
        for _ in range(2):
            batch = trainer.rollout()
            mean = batch["task_reward"].mean().item()
            trainer.update(batch)
            by_hand = math.exp(math.log(weights[-1]) + 0.1 * (math.log(target + 1e-4) - math.log(mean + 1e-4)))
            assert 0.5 < by_hand < 3.0 and trainer.task_weight == pytest.approx(by_hand, rel=1e-12)
            weights.append(trainer.task_weight)
    # both rewards pay >= 0.2 r_pos + 0.8 r_vel ~ 0.7 near standing, above the paper's targets: lambda falls
    assert weights[2] < weights[1] < 1.0


def test_the_paper_preset_builds_policy_value_and_discriminator_at_the_papers_size(tmp_path):
    from padl.cli import main

    out = tmp_path / "paper"
    assert main(["train", "--task", "skill", "--preset", "paper", "--out", str(out), "--num-envs", "2",
                 "--samples", "8", "--set", "ppo.horizon=4", "--set", "ppo.minibatches=1", "--set", "ppo.epochs=1",
                 "--json"]) == 0
    config, tensors, _ = read_checkpoint(out)
    assert config["train"]["network"]["preset"] == "paper"
    for net, first in (("policy", "mean.0.weight"), ("value", "net.0.weight"), ("discriminator", "net.0.weight")):
        layers = [v.shape for k, v in tensors[net].items() if k.endswith(".weight")]
        assert [s[0] for s in layers[:-1]] == [1024, 1024, 512], net
        assert layers[-1][0] == (31 if net == "policy" else 1)
    assert tensors["discriminator"]["net.0.weight"].shape[1] == 2 * 140 + 128  # s, s', z
    cpu = TrainConfig()
    assert cpu.network.disc_hidden == (256, 256) == cpu.network.hidden


def test_the_goal_config_reaches_the_task_and_survives_a_save(tmp_path):
    from padl.character.rotations import heading_angle
    from padl.config import config_to_dict
    from padl.env.tasks.tasks import TaskConfig
    from padl.rl.config import make_run_env, train_config_from_saved

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    rewards = {}
    for cap in (0.5, 1.0):
        cfg = TrainConfig(task="facing", num_envs=4, goal=TaskConfig(facing_reward_cap=cap))
        sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
        with sim:
            state = sim.get_state()
            h = heading_angle(state.root_quat)
            env.task.target[:] = torch.stack((torch.cos(h), torch.sin(h)), dim=-1)  # each faces its target
            rewards[cap] = env.task.reward(state)
    assert torch.allclose(rewards[0.5], torch.full((4,), 0.5)) and torch.allclose(rewards[1.0], torch.ones(4), atol=1e-5)
    saved = config_to_dict(TrainConfig(goal=TaskConfig(facing_reward_cap=1.0)))
    assert train_config_from_saved(saved).goal.facing_reward_cap == 1.0
    del saved["goal"]  # runs saved before the switch: the paper's cap
    assert train_config_from_saved(saved).goal.facing_reward_cap == 0.5


@pytest.mark.parametrize("task", ["facing", "location", "strike"])
def test_a_few_iterations_per_task(tmp_path, task):
    from padl.rl.config import make_run_env

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(task=task, num_envs=4, samples=64, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim:
        metrics = train(env, cfg, tmp_path / task, progress=False)
    config, tensors, _ = read_checkpoint(tmp_path / task)
    assert config["train"]["task"] == task and int(tensors["samples"]) == 64
    weights = [r["task_weight"] for r in metrics["history"]]
    if task == "facing":
        assert weights == [1.0, 1.0]
    else:
        assert all(0.5 <= w <= 3.0 for w in weights)


def test_warm_start_a_task_policy_from_the_skill_policy(tmp_path):
    from padl.rl.config import make_run_env

    skill = _trained(tmp_path, "skill", 64)
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(task="strike", num_envs=4, samples=32, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,)))
    sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim:
        trainer = Trainer(env, cfg)
        trainer.warm_start(skill)
        w_src, w = skill["policy"]["mean.0.weight"], trainer.policy.state_dict()["mean.0.weight"]
        assert w.shape[1] == w_src.shape[1] + 15
        assert torch.equal(w[:, :140], w_src[:, :140]) and torch.equal(w[:, 155:], w_src[:, 140:])
        assert torch.all(w[:, 140:155] == 0)
        # with the goal ignored, the strike policy acts exactly like the skill policy did
        obs = torch.randn(5, env.obs_size)
        skill_obs = torch.cat((obs[:, :140], obs[:, 155:]), dim=1)
        from padl.rl.networks import GaussianPolicy
        from padl.rl.normalizer import RunningNormalizer

        src = GaussianPolicy(268, 31, cfg.network)
        src.load_state_dict(skill["policy"])
        src_norm = RunningNormalizer(268)
        src_norm.load_state_dict(skill["obs_norm"])
        a = trainer.policy.distribution(trainer.obs_norm(obs)).mean
        b = src.distribution(src_norm(skill_obs)).mean
        assert torch.allclose(a, b, atol=1e-5)
        # the goal inputs' statistics start at this run's first observations (variance >= 1)
        first = trainer.obs[:, 140:155].double()
        assert torch.allclose(trainer.obs_norm.mean[140:155], first.mean(0))
        assert torch.allclose(trainer.obs_norm.var[140:155], first.var(0, unbiased=False).clamp_min(1.0))
        assert trainer.obs_norm.var[140:142].min() > 1.0  # the block 2-8 m away (x, y) spreads more than 1 m
        metrics = train(env, cfg, tmp_path / "strike", progress=False, init=skill)
    assert metrics["samples"] == 32
    # a strike run warm-started from a strike run keeps the source's goal statistics too
    sim2, env2 = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim2:
        again = Trainer(env2, cfg)
        strike = read_checkpoint(tmp_path / "strike")[1]
        again.warm_start(strike)
        assert torch.equal(again.obs_norm.mean, strike["obs_norm"]["mean"])
        assert torch.equal(again.obs_norm.var, strike["obs_norm"]["var"])


def test_warm_start_keeps_this_runs_fixed_std_and_copies_a_learned_one(tmp_path):
    from padl.rl.config import make_run_env

    skill = _trained(tmp_path, "skill", 64)  # trained with the default fixed log std
    assert torch.allclose(skill["policy"]["log_std"], torch.full((31,), -2.9))
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    for network, expect in ((NetworkConfig(discriminator_hidden=(32,), log_std=-4.6, log_std_lower_body=-5.0), None),
                            (NetworkConfig(discriminator_hidden=(32,), log_std=-4.6, learn_std=True), -2.9)):
        cfg = TrainConfig(task="skill", num_envs=4, samples=32, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                          network=network)
        sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
        with sim:
            trainer = Trainer(env, cfg)
            before = trainer.policy.log_std.detach().clone()
            trainer.warm_start(skill)
        after = trainer.policy.log_std.detach()
        if expect is None:
            assert torch.equal(after, before) and after.min() == -5.0 and after.max() == -4.6
        else:
            assert torch.allclose(after, torch.full((31,), expect))


def test_init_refuses_a_source_with_another_action_offset(tmp_path, capsys):
    from padl.cli import main

    base = ["--num-envs", "4", "--set", "ppo.horizon=8", "--json"]
    assert main(["train", "--task", "skill", "--out", str(tmp_path / "a"), "--samples", "32", *base]) == 0
    assert main(["train", "--task", "strike", "--out", str(tmp_path / "b"), "--samples", "32",
                 "--init", str(tmp_path / "a"), *base]) == 0
    assert main(["train", "--task", "strike", "--out", str(tmp_path / "c"), "--samples", "32", "--init",
                 str(tmp_path / "a"), "--set", "env.action_offset=mid_range", *base]) == 2
    assert "env.action_offset=default_pose" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_a_loaded_policy_holds_the_runs_networks_and_the_eval_env_its_conditions(tmp_path):
    from padl.rl.evaluate import EvalConditions, open_env
    from padl.rl.policy import load_policy

    saved = _trained(tmp_path, "run", 32)
    loaded = load_policy(tmp_path / "run")
    for name, module in (("policy", loaded.policy), ("discriminator", loaded.discriminator),
                         ("obs_norm", loaded.obs_norm), ("disc_norm", loaded.disc_norm)):
        for key, value in module.state_dict().items():
            assert torch.equal(value, saved[name][key]), (name, key)
    assert loaded.task_weight == float(saved["task_weight"])
    sim, env = open_env(loaded, EvalConditions(start="reference"), num_envs=3, seed=0)
    with sim:
        env.reset()
        assert env.num_envs == 3 and env.config.rsi_prob == 1.0 and bool(env.tracked.all())


def test_the_eval_env_overrides_the_goal_config_and_refuses_unknown_keys(tmp_path):
    from padl.errors import PadlError
    from padl.rl.evaluate import EvalConditions, open_env
    from padl.rl.policy import load_policy

    _trained(tmp_path, "run", 32)
    sim, env = open_env(load_policy(tmp_path / "run"), EvalConditions(goal=["min_distance=3", "facing_point_prob=1"]),
                        num_envs=2, seed=0, threads=1)
    with sim:
        assert env.task.config.min_distance == 3.0 and env.task.config.facing_point_prob == 1.0
        assert sim.threads == 1  # one stepping thread (the default is one per core)
    with pytest.raises(PadlError, match="unknown key"):
        open_env(load_policy(tmp_path / "run"), EvalConditions(goal=["no_such_key=1"]), num_envs=2, seed=0)
    with pytest.raises(PadlError, match="facing_point_prob"):
        open_env(load_policy(tmp_path / "run"), EvalConditions(goal=["facing_point_prob=2"]), num_envs=2, seed=0)
    with pytest.raises(PadlError, match="the skill task has none"):
        open_env(load_policy(tmp_path / "run"), EvalConditions(distance=(3.0, 3.0)), num_envs=2, seed=0)
    for bad in (dict(start="sitting"), dict(distance=(4.0, 3.0)), dict(skill_text="  ")):
        with pytest.raises(PadlError):
            EvalConditions(**bad)


def _tiny_task_run(out, task, num_envs, samples, seed=0):
    """A few-iteration run of `task` written to `out`; -> the shipped embedding's clip latents."""
    from padl.rl.config import make_run_env

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(task=task, num_envs=num_envs, samples=samples, seed=seed,
                      ppo=PPOConfig(horizon=8, epochs=1, minibatches=2), network=NetworkConfig(discriminator_hidden=(32,)))
    sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim:
        train(env, cfg, out, progress=False)
    return latents


def test_eval_under_fixed_starts_and_skills_reports_block_distances(tmp_path, monkeypatch):
    from padl.rl.evaluate import EvalConditions, evaluate_task

    _tiny_task_run(tmp_path / "loc", "location", num_envs=4, samples=32)
    real_step, seen, speeds, ends = TaskEnv.step, [], [], []

    def step(self, actions):
        out = real_step(self, actions)
        seen.append((self.clips.clone(), self.tracked.clone()))
        st = out.state
        to_block = st.object_pos[:, 0, :2] - st.root_pos[:, :2]
        speeds.append((st.root_lin_vel[:, :2] * to_block).sum(-1) / to_block.norm(dim=-1))  # by hand
        ends.append(out.terminated | out.truncated)
        return out

    monkeypatch.setattr(TaskEnv, "step", step)
    out = evaluate_task(tmp_path / "loc", episodes=2, conditions=EvalConditions(start="standing", clips=["walk"]))
    walk = MotionLibrary(load_dataset()).index("walk")
    assert all((c == walk).all() and not t.any() for c, t in seen)  # only walk, every start standing
    assert 2.0 <= out["mean_start_distance_m"] <= 8.0  # the task's target range
    assert out["mean_closest_distance_m"] <= out["mean_start_distance_m"]
    # both episodes ran side by side in one round: each one's mean approach speed up to its end, by hand
    v, done = torch.stack(speeds), torch.stack(ends)
    last = [int(done[:, i].nonzero()[0]) for i in range(2)]
    by_hand = sum(v[: k + 1, i].mean().item() for i, k in enumerate(last)) / 2
    assert out["mean_approach_speed_mps"] == pytest.approx(by_hand, abs=1e-3)
    near = evaluate_task(tmp_path / "loc", episodes=2, conditions=EvalConditions(start="standing", distance=(3, 3)))
    assert near["mean_start_distance_m"] == pytest.approx(3.0, abs=1e-3)


def test_eval_under_a_skill_text_conditions_every_episode_on_its_latent(tmp_path, monkeypatch):
    """`--skill-text`: the policy sees the command's text latent (the observation's last D
    entries) at every step of every episode, resets included, whatever the episode's clip, and
    the discriminator scores the episode under it."""
    from padl.embedding.space import SkillSpace
    from padl.rl.evaluate import EvalConditions, evaluate_task

    latents = _tiny_task_run(tmp_path / "run", "strike", num_envs=2, samples=16)
    z = SkillSpace.load().encode_text(["shield charge forward"])[0]
    real_step, seen = TaskEnv.step, []

    def step(self, actions):
        out = real_step(self, actions)
        seen.append((out.obs[:, -z.shape[0]:].clone(), out.latents.clone(), self.clips.clone()))
        return out

    monkeypatch.setattr(TaskEnv, "step", step)
    out = evaluate_task(tmp_path / "run", episodes=3, conditions=EvalConditions(skill_text="shield charge forward"))
    assert out["conditions"]["skill_text"] == "shield charge forward"
    obs_z, disc_z, clips = (torch.stack(x) for x in zip(*seen))
    assert (clips != clips[0]).any()  # episodes ended and others began (an untrained policy falls)
    assert torch.allclose(obs_z, z.expand_as(obs_z)) and torch.allclose(disc_z, z.expand_as(disc_z))
    assert not torch.allclose(latents[clips[0]].float(), z.expand(clips.shape[1], -1))  # not the clips' own z


def test_evaluation_places_blocks_in_any_direction_whatever_the_curriculum(tmp_path):
    from padl.env.tasks.tasks import TaskConfig
    from padl.rl.config import make_run_env
    from padl.rl.evaluate import EvalConditions, open_env
    from padl.rl.policy import load_policy

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(task="location", num_envs=4, samples=32, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,)),
                      goal=TaskConfig(block_angle_deg=10.0, block_angle_curriculum_samples=10**9, face_block_weight=0.5))
    sim, env = make_run_env(cfg, MotionLibrary(load_dataset()), latents)
    with sim:
        assert env.task.angle_limit_deg() == 10.0
        train(env, cfg, tmp_path / "loc", progress=False)
    sim, env = open_env(load_policy(tmp_path / "loc"), EvalConditions(start="standing"), num_envs=64, seed=0)
    with sim:
        env.reset()
        assert env.task.angle_limit_deg() == 180.0 and env.task.config.face_block_weight == 0.5  # the run's reward
        goal = env.task.goal_features(sim.get_state())
        assert (goal[:, 0] < 0).any()  # some blocks behind the character


def _random_source(net, task="location"):
    """A `task` trainer with random first-layer weights and normaliser statistics, to warm-start
    from -> (library, latents, trainer, its state tensors, its first observation)."""
    from padl.rl.config import make_run_env

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    lib = MotionLibrary(load_dataset())
    sim, env = make_run_env(TrainConfig(task=task, num_envs=4, network=net), lib, latents)
    with sim:
        source = Trainer(env, TrainConfig(task=task, num_envs=4, network=net))
        with torch.no_grad():
            source.policy.mean[0].weight.normal_()
        source.obs_norm.update(torch.randn(50, env.obs_size) * 3 + 1)
        return lib, latents, source, source.state_tensors(), source.obs.clone()


def test_a_strike_warm_start_from_location_keeps_the_target_position_inputs(tmp_path):
    from padl.rl.config import make_run_env

    net = NetworkConfig(discriminator_hidden=(32,))
    lib, latents, source, tensors, _ = _random_source(net)
    char = source.env.char_obs_size
    for source_task, carried in (("location", True), (None, False)):
        cfg = TrainConfig(task="strike", num_envs=4, network=net)
        sim, env = make_run_env(cfg, lib, latents)
        with sim:
            trainer = Trainer(env, cfg)
            trainer.warm_start(tensors, source_task)
            w, src_w = trainer.policy.mean[0].weight, tensors["policy"]["mean.0.weight"]
            assert torch.equal(w[:, :char], src_w[:, :char]) and torch.equal(w[:, char + 15:], src_w[:, char + 2:])
            assert not w[:, char + 2:char + 15].any()  # the block's height, rotation, velocities: new
            if carried:  # heading-frame x, y of the block: the location goal's two inputs
                assert torch.equal(w[:, char:char + 2], src_w[:, char:char + 2])
                assert torch.equal(trainer.obs_norm.mean[char:char + 2], tensors["obs_norm"]["mean"][char:char + 2])
            else:
                assert not w[:, char:char + 2].any()
            assert torch.equal(trainer.obs_norm.mean[char + 15:], tensors["obs_norm"]["mean"][char + 2:])


def test_a_facing_warm_start_from_location_reads_the_direction_as_a_distant_block(tmp_path):
    from padl.env.tasks.tasks import TaskConfig
    from padl.rl.config import make_run_env

    net = NetworkConfig(discriminator_hidden=(32,))
    lib, latents, source, tensors, obs = _random_source(net)
    block_obs = obs.clone()
    char = source.env.char_obs_size
    cfg = TrainConfig(task="facing", num_envs=4, network=net, goal=TaskConfig(direction_block_m=4.0))
    sim, env = make_run_env(cfg, lib, latents)
    with sim:
        trainer = Trainer(env, cfg)
        trainer.warm_start(tensors, "location")
    angles = torch.tensor([0.3, 2.0, -1.2, 3.0])
    direction = torch.stack((angles.cos(), angles.sin()), dim=-1)
    obs[:, char:char + 2] = direction
    block_obs[:, char:char + 2] = 4.0 * direction  # a block 4 m away along d*
    with torch.no_grad():
        facing = trainer.policy.distribution(trainer.obs_norm(obs)).mean
        location = source.policy.distribution(source.obs_norm(block_obs)).mean
    torch.testing.assert_close(facing, location, rtol=1e-4, atol=1e-4)
    assert not torch.allclose(facing, source.policy.distribution(source.obs_norm(obs)).mean, atol=1e-3)


def test_a_warm_start_between_unrelated_goals_of_one_size_starts_them_fresh(tmp_path):
    from padl.rl.config import make_run_env

    net = NetworkConfig(discriminator_hidden=(32,))
    lib, latents, source, tensors, _ = _random_source(net, "facing")
    char = source.env.char_obs_size
    cfg = TrainConfig(task="location", num_envs=4, network=net)  # a 2-D goal too, but a block position
    sim, env = make_run_env(cfg, lib, latents)
    with sim:
        trainer = Trainer(env, cfg)
        trainer.warm_start(tensors, "facing")
        w, src_w = trainer.policy.mean[0].weight, tensors["policy"]["mean.0.weight"]
        assert not w[:, char:char + 2].any() and torch.equal(w[:, char + 2:], src_w[:, char + 2:])
        mean = trainer.obs[:, char:char + 2].double().mean(0)  # this run's first blocks, not the directions'
        torch.testing.assert_close(trainer.obs_norm.mean[char:char + 2], mean.to(trainer.obs_norm.mean.dtype))


def _small_trainer(sim, cfg):
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, cfg.env, torch.Generator().manual_seed(0))
    return Trainer(env, cfg)


def test_the_normaliser_is_fixed_during_a_rollout_and_takes_in_its_observations_after_it():
    cfg = TrainConfig(num_envs=4, ppo=PPOConfig(horizon=8), network=NetworkConfig(discriminator_hidden=(32,)))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        trainer = _small_trainer(sim, cfg)
        trainer.obs_norm.update(trainer.obs + 1.0)  # some statistics other than the first observations'
        before = {k: v.clone() for k, v in trainer.obs_norm.state_dict().items()}
        torch.set_num_threads(2)
        batch = trainer.rollout()
        assert torch.get_num_threads() == 2  # the rollout's own thread settings do not leak out
        raw = batch["raw_obs"]
        fixed = type(trainer.obs_norm)(raw.shape[1])
        fixed.load_state_dict(before)
        assert torch.allclose(batch["obs"], fixed(raw))  # every step normalised with the statistics before it
        fixed.update(raw)  # then all 32 observations folded in at once
        after = trainer.obs_norm.state_dict()
        assert after["count"].item() == before["count"].item() + 32
        assert all(torch.allclose(after[k], fixed.state_dict()[k]) for k in ("mean", "var"))
        assert not torch.allclose(trainer.obs_norm(raw), batch["obs"])  # (the statistics did move)


def test_a_fresh_runs_first_rollout_is_normalised_with_its_first_observations():
    cfg = TrainConfig(num_envs=4, ppo=PPOConfig(horizon=4), network=NetworkConfig(discriminator_hidden=(32,)))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        trainer = _small_trainer(sim, cfg)
        first = trainer.obs.clone()
        batch = trainer.rollout()
    var, mean = torch.var_mean(first.double(), dim=0, unbiased=False)
    by_hand = ((first.double() - mean) / torch.sqrt(var + trainer.obs_norm.eps)).clamp(-5, 5).float()
    assert torch.allclose(batch["obs"][:4], by_hand, atol=1e-5)
    # then the rest of the rollout is folded in: each of its 16 observations counted once
    assert trainer.obs_norm.count.item() == 16
    all_var, all_mean = torch.var_mean(batch["raw_obs"].double(), dim=0, unbiased=False)
    torch.testing.assert_close(trainer.obs_norm.mean.double(), all_mean)
    torch.testing.assert_close(trainer.obs_norm.var.double(), all_var)


def test_eval_splits_success_by_the_targets_side_at_the_start(tmp_path, monkeypatch):
    """Each episode lands in the side of its block's bearing when it starts, computed by hand."""
    from padl.env.tasks.tasks import bearing_side
    from padl.rl.evaluate import evaluate_task

    _tiny_task_run(tmp_path / "loc", "location", num_envs=4, samples=32)
    real_reset, starts = TaskEnv.reset, []

    def reset(self):
        obs = real_reset(self)
        st = self.sim.get_state()
        to_block = st.object_pos[:, 0, :2] - st.root_pos[:, :2]
        heading = torch.atan2(to_block[:, 1], to_block[:, 0]) - heading_angle(st.root_quat)
        starts.append([bearing_side(math.degrees(math.remainder(float(h), 2 * math.pi))) for h in heading])
        return obs

    monkeypatch.setattr(TaskEnv, "reset", reset)
    out = evaluate_task(tmp_path / "loc", episodes=6, conditions=None)
    assert set(out["by_side"]) == {"ahead", "left", "right", "behind"}
    assert sum(v["episodes"] for v in out["by_side"].values()) == 6
    counted = [side for round_ in starts for side in round_][:6]  # 6 envs of one round: each once
    assert {side: counted.count(side) for side in out["by_side"]} == {k: v["episodes"] for k, v in out["by_side"].items()}
    for v in out["by_side"].values():
        assert v["success_rate"] is None if v["episodes"] == 0 else 0.0 <= v["success_rate"] <= 1.0


def test_every_round_of_an_evaluation_meets_the_same_goals_whatever_the_policy(tmp_path, monkeypatch):
    """Two policies that fall at different times restart different numbers of episodes within a
    round; the next round's starts and goals are still the same for both."""
    from padl.rl.evaluate import evaluate_task

    for seed in (1, 2):
        _tiny_task_run(tmp_path / f"loc{seed}", "location", num_envs=4, samples=32, seed=seed)
    real_reset, goals = TaskEnv.reset, {}

    def reset(self):
        obs = real_reset(self)
        goals.setdefault(current, []).append(self.sim.get_state().object_pos[:, 0, :2].clone())
        return obs

    monkeypatch.setattr(TaskEnv, "reset", reset)
    lengths = {}
    for seed in (1, 2):
        current = seed
        out = evaluate_task(tmp_path / f"loc{seed}", episodes=40, seed=5)
        lengths[seed] = out["mean_episode_s"]
    assert len(goals[1]) == len(goals[2]) == 2  # two rounds: 32 episodes, then 8
    assert lengths[1] != lengths[2]  # the policies differ
    for a, b in zip(goals[1], goals[2]):
        assert torch.equal(a, b)
