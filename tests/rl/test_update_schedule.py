"""The update's schedule (value and discriminator passes, the gradient penalty's share) and the
phase timing of a run."""

import pytest
import torch

from padl.checkpoint import read_checkpoint
from padl.config import apply_overrides
from padl.embedding.space import default_checkpoint_dir
from padl.env.task_env import EnvConfig, TaskEnv
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.config import DiscriminatorConfig, PPOConfig, TrainConfig
from padl.rl.discriminator import JointDiscriminator, discriminator_loss
from padl.rl.networks import NetworkConfig
from padl.rl.phases import PhaseTimes, per_sample_us
from padl.rl.trainer import Trainer, train
from padl.sim import SimConfig, make_simulator


def _cfg(samples=96, **disc) -> TrainConfig:
    return TrainConfig(num_envs=4, samples=samples, ppo=PPOConfig(horizon=8, epochs=3, minibatches=2, value_epochs=1),
                       discriminator=DiscriminatorConfig(epochs=2, **disc), network=NetworkConfig(discriminator_hidden=(32,)))


def _env(sim) -> TaskEnv:
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    return TaskEnv(sim, MotionLibrary(load_dataset()), latents, EnvConfig(), torch.Generator().manual_seed(3))


def _adam_steps(optimizer: torch.optim.Optimizer, params) -> set[int]:
    return {int(optimizer.state[p]["step"]) for p in params if p in optimizer.state}


def test_the_value_and_the_discriminator_train_in_the_first_passes_only():
    with make_simulator(SimConfig(num_envs=4)) as sim:
        t = Trainer(_env(sim), _cfg())
        value_before = [p.detach().clone() for p in t.value.parameters()]
        stats = t.update(t.rollout())
    # 3 policy passes x 2 minibatches; the value in the first pass, the discriminator in two
    assert _adam_steps(t.optimizer, list(t.policy.mean.parameters())) == {6}
    assert _adam_steps(t.optimizer, list(t.value.parameters())) == {2}
    assert _adam_steps(t.disc_optimizer, list(t.disc.parameters())) == {4}
    assert any(not torch.equal(a, b) for a, b in zip(value_before, t.value.parameters()))
    assert all(torch.isfinite(torch.tensor(v)) for v in stats.values())


def test_in_the_policy_warmup_only_the_value_and_the_discriminator_learn():
    cfg = _cfg()
    cfg.ppo.policy_warmup_samples = 40  # one rollout is 4 envs x 8 steps = 32 samples
    with make_simulator(SimConfig(num_envs=4)) as sim:
        t = Trainer(_env(sim), cfg)
        policy_before = [p.detach().clone() for p in t.policy.parameters()]
        value_before = [p.detach().clone() for p in t.value.parameters()]
        stats = t.update(t.rollout())  # samples 32: within the warmup
        assert all(torch.equal(a, b) for a, b in zip(policy_before, t.policy.parameters()))
        assert any(not torch.equal(a, b) for a, b in zip(value_before, t.value.parameters()))
        assert _adam_steps(t.optimizer, list(t.policy.mean.parameters())) == set()
        assert _adam_steps(t.optimizer, list(t.value.parameters())) == {2}  # its own first pass
        assert _adam_steps(t.disc_optimizer, list(t.disc.parameters())) == {4}
        assert stats["policy_loss"] == 0.0 and stats["value_loss"] > 0
        t.update(t.rollout())  # samples 64: past it, the policy's 6 steps
        assert _adam_steps(t.optimizer, list(t.policy.mean.parameters())) == {6}
        assert _adam_steps(t.optimizer, list(t.value.parameters())) == {4}
    assert any(not torch.equal(a, b) for a, b in zip(policy_before, t.policy.parameters()))


def test_a_run_with_the_schedule_resumes_bit_for_bit(tmp_path):
    def run(name, samples, resume=False):
        torch.manual_seed(5)
        with make_simulator(SimConfig(num_envs=4)) as sim:
            train(_env(sim), _cfg(samples, gp_fraction=0.5), tmp_path / name, progress=False, resume=resume)
        return read_checkpoint(tmp_path / name)[1]

    straight = run("straight", 96)
    run("halves", 64)
    resumed = run("halves", 96, resume=True)
    for net in ("policy", "value", "discriminator"):
        for key in straight[net]:
            assert torch.equal(straight[net][key], resumed[net][key]), (net, key)


def test_the_gradient_penalty_on_a_share_of_the_rows_is_their_mean_squared_gradient():
    torch.manual_seed(0)
    disc = JointDiscriminator(6, 3, (16, 16))
    s, s2, z = torch.randn(8, 6), torch.randn(8, 6), torch.randn(8, 3)
    policy = disc(torch.randn(8, 6), torch.randn(8, 6), z)
    k = 3
    rs, rs2 = s[:k].clone().requires_grad_(True), s2[:k].clone().requires_grad_(True)
    real = torch.cat((disc(rs, rs2, z[:k]), disc(s[k:], s2[k:], z[k:])))
    loss = discriminator_loss(real, policy, policy.new_zeros(0), (rs, rs2), 0.5, 5.0, penalised=k)
    expected = []
    for i in range(k):  # one row at a time, by hand
        a, b = s[i:i + 1].clone().requires_grad_(True), s2[i:i + 1].clone().requires_grad_(True)
        ga, gb = torch.autograd.grad(disc(a, b, z[i:i + 1]).sum(), (a, b))
        expected.append((ga**2).sum() + (gb**2).sum())
    assert loss.grad_penalty.item() == pytest.approx(torch.stack(expected).mean().item(), rel=1e-5)
    # the real term still averages every real row
    assert loss.real.item() == pytest.approx(torch.nn.functional.softplus(-real).mean().item(), rel=1e-6)


@pytest.mark.parametrize("override, words", [
    ("ppo.value_epochs=5", "ppo.value_epochs"), ("ppo.epochs=0", "ppo.epochs"),
    ("ppo.policy_warmup_samples=-1", "ppo.policy_warmup_samples"),
    ("discriminator.epochs=9", "cannot exceed"), ("discriminator.gp_fraction=0", "gp_fraction"),
    ("discriminator.gp_fraction=1.5", "gp_fraction"), ("discriminator.epochs=-1", "discriminator.epochs"),
])
def test_a_schedule_that_cannot_run_is_refused(override, words):
    with pytest.raises(PadlError, match=words):
        apply_overrides(TrainConfig(), [override])


def test_phase_times_per_sample():
    times = PhaseTimes(physics=0.2, rollout=0.5, update_ppo=0.25, update_disc=0.05)
    assert per_sample_us(times, 10_000) == {"physics_us": 20.0, "rollout_other_us": 30.0, "update_ppo_us": 25.0,
                                            "update_disc_us": 5.0, "total_us": 80.0}
    later = times.copy()
    with later.timing("update_disc"):
        sum(range(1000))
    assert later.minus(times).update_disc > 0 and later.minus(times).physics == 0


def test_a_runs_phases_add_up_to_no_more_than_its_wall_time(tmp_path):
    with make_simulator(SimConfig(num_envs=4)) as sim:
        metrics = train(_env(sim), _cfg(), tmp_path / "run", progress=False)
    phases = metrics["phases"]
    assert all(phases[k] > 0 for k in ("physics_us", "rollout_other_us", "update_ppo_us", "update_disc_us"))
    assert phases["total_us"] <= 1e6 / metrics["samples_per_s"] * 1.01
    assert phases["total_us"] >= 0.5e6 / metrics["samples_per_s"]  # the phases are most of the time


def test_fused_adam_takes_the_steps_the_default_adam_takes():
    """`ppo.fused_adam` (one kernel over all parameters, the recipes' setting) changes how Adam
    is computed, not what it computes: from the same start, one update of each ends with the
    same networks up to rounding, and both moved."""
    ends, starts = {}, {}
    for fused in (False, True):
        cfg = _cfg()
        cfg.ppo.fused_adam = fused
        with make_simulator(SimConfig(num_envs=4)) as sim:
            t = Trainer(_env(sim), cfg)
            assert all(o.defaults["fused"] is (True if fused else None) for o in (t.optimizer, t.disc_optimizer))
            nets = lambda: [p.detach().clone() for m in (t.policy, t.value, t.disc) for p in m.parameters()]  # noqa: E731
            starts[fused] = nets()
            t.update(t.rollout())
            ends[fused] = nets()
    assert all(torch.equal(a, b) for a, b in zip(starts[False], starts[True]))
    assert any(not torch.equal(a, b) for a, b in zip(starts[False], ends[False]))
    for a, b in zip(ends[False], ends[True]):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
