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
