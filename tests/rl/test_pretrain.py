import torch

from padl.character.layout import default_layout
from padl.embedding.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.env.actions import action_to_pd_targets, make_action_mapping
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.networks import GaussianPolicy, NetworkConfig
from padl.rl.normalizer import RunningNormalizer
from padl.rl.pretrain import fit_policy_mean, reference_actions

DT = 1.0 / 30.0


def _data():
    library = MotionLibrary(load_dataset())
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    mapping = make_action_mapping(default_layout(), "default_pose")
    return library, latents, mapping


def test_reference_actions_lead_to_each_clips_next_pose():
    library, latents, mapping = _data()
    inputs, actions = reference_actions(library, mapping, latents, DT)
    frames = sum(len(torch.arange(0.0, float(d) - DT + 1e-9, DT)) for d in library.duration)
    assert inputs.shape == (frames, 140 + latents.shape[1]) and actions.shape == (frames, 31)
    # a frame of clip 0 halfway: its input is that frame's observation and z, its action's
    # PD targets the clip's pose one control step later
    k = 10
    t = torch.tensor([k * DT], dtype=torch.float64)
    obs = library.observations(library.state(torch.tensor([0]), t)).float()
    assert torch.allclose(inputs[k, :140], obs[0], atol=1e-5)
    assert torch.allclose(inputs[k, 140:], latents[0].float())
    nxt = torch.clamp(library.state(torch.tensor([0]), t + DT).qpos[:, 7:].float(), mapping.low, mapping.high)
    assert torch.allclose(action_to_pd_targets(actions[k : k + 1], mapping), nxt, atol=1e-4)


def test_fitting_the_policy_mean_brings_it_to_the_reference_actions():
    library, latents, mapping = _data()
    inputs, actions = reference_actions(library, mapping, latents, DT)
    torch.manual_seed(0)
    policy = GaussianPolicy(inputs.shape[1], 31, NetworkConfig())
    norm = RunningNormalizer(inputs.shape[1])
    fit = fit_policy_mean(policy, norm, inputs, actions, epochs=20)
    assert fit["frames"] == len(inputs) and norm.count > 0
    assert fit["mse_after"] < 0.2 * fit["mse_before"]
    with torch.no_grad():
        err = (policy.distribution(norm(inputs)).mean - actions).square().mean()
    assert abs(float(err) - fit["mse_after"]) < 1e-4
