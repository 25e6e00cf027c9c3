import torch

from padl.rl.networks import PRESETS, GaussianPolicy, NetworkConfig, ValueNet
from padl.rl.normalizer import RunningNormalizer


def test_running_normalizer_matches_batch_statistics():
    g = torch.Generator().manual_seed(0)
    data = torch.randn(1000, 3, generator=g, dtype=torch.float64) * torch.tensor([1.0, 5.0, 0.1]) + torch.tensor([2.0, -1.0, 0.0])
    norm = RunningNormalizer(3)
    for chunk in data.split(137):
        norm.update(chunk)
    assert torch.allclose(norm.mean, data.mean(0), atol=1e-10)
    assert torch.allclose(norm.var, data.var(0, unbiased=False), atol=1e-10)
    out = norm(data)
    assert torch.allclose(out.mean(0), torch.zeros(3, dtype=torch.float64), atol=1e-6)
    assert out.abs().max() <= 5.0
    restored = RunningNormalizer(3)
    restored.load_state_dict(norm.state_dict())
    assert torch.equal(restored(data), out)


def test_policy_and_value_shapes_presets():
    assert PRESETS["paper"] == (1024, 1024, 512)
    cfg = NetworkConfig()
    pi, v = GaussianPolicy(140 + 128, 31, cfg), ValueNet(140 + 128, cfg)
    obs = torch.randn(7, 268)
    d = pi.distribution(obs)
    a = d.sample()
    assert a.shape == (7, 31) and pi.log_prob(obs, a).shape == (7,) and v(obs).shape == (7,)
    assert not pi.log_std.requires_grad  # fixed by default
    assert d.mean.abs().max() < 0.5  # starts near zero actions
    assert GaussianPolicy(10, 3, NetworkConfig(learn_std=True)).log_std.requires_grad


def test_normalizer_forward_follows_every_change_of_its_statistics():
    g = torch.Generator().manual_seed(0)
    norm = RunningNormalizer(3)
    x = torch.randn(50, 3, generator=g) * torch.tensor([1.0, 2.0, 3.0]) + 4.0
    expect = lambda: ((x - norm.mean.float()) / torch.sqrt(norm.var.float() + norm.eps)).clamp(-5, 5)  # noqa: E731
    assert torch.allclose(norm(x), x.clamp(-5, 5), atol=1e-4)  # fresh: mean 0, var 1
    norm.update(x)
    assert torch.allclose(norm(x), expect(), atol=1e-5)
    assert abs(float(norm(x).mean())) < 1e-5
    norm.mean[0] += 1.0  # in-place edits (warm starts do this) are seen too
    assert torch.allclose(norm(x), expect(), atol=1e-5)
    other = RunningNormalizer(3)
    other.update(2 * x)
    norm.load_state_dict(other.state_dict())
    assert torch.allclose(norm(x), expect(), atol=1e-5)
    assert torch.allclose(norm(x.double()), expect().double(), atol=1e-5)


def test_hidden_layers_override_the_preset_and_survive_the_saved_config():
    from padl.config import apply_overrides, config_to_dict
    from padl.rl.config import TrainConfig, train_config_from_saved

    cfg = apply_overrides(TrainConfig(), ["network.hidden_layers=[64, 32]"])
    assert cfg.network.hidden == (64, 32) and cfg.network.preset == "cpu"
    widths = [m.out_features for m in GaussianPolicy(10, 3, cfg.network).mean if isinstance(m, torch.nn.Linear)]
    assert widths == [64, 32, 3]
    assert train_config_from_saved(config_to_dict(cfg)).network.hidden == (64, 32)
    assert TrainConfig().network.hidden == PRESETS["cpu"]


def test_lower_body_actions_can_start_with_their_own_std():
    from padl.character.layout import hinge_names

    pi = GaussianPolicy(10, 31, NetworkConfig(log_std=-2.9, log_std_lower_body=-4.6))
    std = dict(zip(hinge_names(), pi.log_std.tolist()))
    for hinge in ("abdomen_x", "right_hip_y", "left_knee", "right_ankle_z"):
        assert abs(std[hinge] + 4.6) < 1e-6, hinge
    for hinge in ("neck_x", "right_shoulder_y", "left_elbow", "right_hand_z"):
        assert abs(std[hinge] + 2.9) < 1e-6, hinge
    assert sum(abs(v + 4.6) < 1e-6 for v in std.values()) == 3 + 2 * (3 + 1 + 3)
    import pytest

    with pytest.raises(ValueError):
        GaussianPolicy(10, 3, NetworkConfig(log_std_lower_body=-4.6))


def test_bf16_value_and_discriminator_stay_close_to_float32_and_keep_the_gradient_penalty():
    from padl.rl.discriminator import JointDiscriminator, discriminator_loss
    from padl.rl.precision import bf16_fast_on_this_cpu, resolve_bf16

    assert resolve_bf16(None) == bf16_fast_on_this_cpu()
    assert resolve_bf16(False) is False and resolve_bf16(True) is True
    torch.manual_seed(0)
    obs = torch.randn(256, 40)
    v32 = ValueNet(40, NetworkConfig(hidden_layers=(64, 64)))
    v16 = ValueNet(40, NetworkConfig(hidden_layers=(64, 64)), bf16=True)
    v16.load_state_dict(v32.state_dict())  # same parameters (float32 in both)
    out32, out16 = v32(obs), v16(obs)
    assert out16.dtype == torch.float32 and not torch.equal(out16, out32)  # bfloat16 products did run
    assert (out16 - out32).abs().max() < 0.02 * out32.std() + 1e-3
    d32, d16 = JointDiscriminator(20, 8, (64, 64)), JointDiscriminator(20, 8, (64, 64), bf16=True)
    d16.load_state_dict(d32.state_dict())
    s, s2, z = torch.randn(128, 20), torch.randn(128, 20), torch.randn(128, 8)
    results = []
    for disc in (d32, d16):
        rs, rs2 = s.clone().requires_grad_(True), s2.clone().requires_grad_(True)
        loss = discriminator_loss(disc(rs, rs2, z), disc(s2, s, z), disc(s, s, z), (rs, rs2), 0.5, 5.0)
        loss.total.backward()
        results.append((loss, [p.grad.clone() for p in disc.parameters()]))
    (l32, g32), (l16, g16) = results
    assert l16.total.dtype == torch.float32 and l16.grad_penalty > 0
    assert abs(l16.total.item() - l32.total.item()) < 0.02 * abs(l32.total.item())
    assert abs(l16.grad_penalty.item() - l32.grad_penalty.item()) < 0.05 * l32.grad_penalty.item()
    for a, b in zip(g32, g16):  # the parameter gradients point the same way
        assert torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0) > 0.99


def test_a_saved_config_of_another_format_is_refused_in_one_line():
    import pytest

    from padl.config import config_to_dict
    from padl.errors import PadlError
    from padl.rl.config import TrainConfig, train_config_from_saved

    saved = config_to_dict(TrainConfig())
    saved["ppo"]["disc_lr"] = 1e-4  # a key of an older format
    with pytest.raises(PadlError, match=r"RUN/config.yaml: train.ppo: unknown key\(s\) disc_lr"):
        train_config_from_saved(saved, "RUN/config.yaml")
    assert train_config_from_saved(config_to_dict(TrainConfig())).network.bf16 is None


def test_a_bf16_policy_scores_its_actions_alike_in_rollout_and_update_batches():
    """The rollout samples and scores actions in steps of all environments on one thread; the update
    re-scores them in shuffled minibatches on every core: with the policy in bfloat16 both must give
    the same log-probabilities, so PPO's first ratio is exactly 1, while they do differ from float32."""
    torch.manual_seed(0)
    cfg = NetworkConfig(hidden_layers=(128, 128), log_std_lower_body=-3.5)
    p32 = GaussianPolicy(60, 31, cfg)
    for m in p32.mean:  # a policy past its start: outputs of the size of the actions
        if isinstance(m, torch.nn.Linear):
            torch.nn.init.normal_(m.weight, std=m.in_features ** -0.5)
    p16 = GaussianPolicy(60, 31, cfg, bf16=True)
    p16.load_state_dict(p32.state_dict())
    obs = torch.randn(1024, 60)
    from padl.rl.threads import torch_threads

    with torch.no_grad():
        with torch_threads(1):  # as the rollout runs
            steps = [p16.distribution(obs[i:i + 128]) for i in range(0, 1024, 128)]
            actions = torch.cat([d.sample() for d in steps])
            rollout = torch.cat([d.log_prob(actions[i * 128:(i + 1) * 128]).sum(-1) for i, d in enumerate(steps)])
        update, order = torch.empty(1024), torch.randperm(1024)
        with torch_threads(2):  # every core, as the update runs
            for idx in order.split(256):
                update[idx] = p16.log_prob(obs[idx], actions[idx])
        float32 = p32.log_prob(obs, actions)
    assert torch.equal(update, rollout)
    assert (float32 - rollout).abs().max() > 1e-3  # bfloat16 products did run
    with torch.no_grad():
        mean16, mean32 = p16.distribution(obs).mean, p32.distribution(obs).mean
    assert (mean16 - mean32).abs().max() < 0.02 * mean32.std()
    loss16, loss32 = p16.log_prob(obs, actions).mean(), p32.log_prob(obs, actions).mean()
    g16 = torch.autograd.grad(loss16, list(p16.mean.parameters()))
    g32 = torch.autograd.grad(loss32, list(p32.mean.parameters()))
    for a, b in zip(g32, g16):  # the update's gradients point the same way (the log-probability's
        # 1/std^2 magnifies bfloat16's error in the mean: a tenth of the lower body's std here)
        assert torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0) > 0.9


def test_the_policy_precision_follows_the_config_in_training_and_in_a_loaded_checkpoint(tmp_path):
    from padl.checkpoint import read_checkpoint
    from padl.config import config_to_dict
    from padl.rl.config import TrainConfig, train_config_from_saved

    assert NetworkConfig().bf16_policy is False  # float32 unless a recipe asks
    saved = config_to_dict(TrainConfig(network=NetworkConfig(bf16_policy=True)))
    assert train_config_from_saved(saved).network.bf16_policy is True
    from padl.embedding.space import default_checkpoint_dir
    from padl.env.task_env import EnvConfig, TaskEnv
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary
    from padl.rl.config import PPOConfig
    from padl.rl.policy import load_policy
    from padl.rl.trainer import train
    from padl.sim import SimConfig, make_simulator

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    cfg = TrainConfig(num_envs=4, samples=64, ppo=PPOConfig(horizon=8, epochs=1, minibatches=2),
                      network=NetworkConfig(discriminator_hidden=(32,), bf16_policy=True))
    with make_simulator(SimConfig(num_envs=4)) as sim:
        env = TaskEnv(sim, MotionLibrary(load_dataset()), latents, EnvConfig(), torch.Generator().manual_seed(0))
        metrics = train(env, cfg, tmp_path / "run", progress=False)
    assert metrics["samples"] == 64
    assert load_policy(tmp_path / "run").policy.bf16 is True
