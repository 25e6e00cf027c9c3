"""Untrained tiny task policies, saved as `padl train` runs, for the control tests."""

import pytest

from padl.embedding.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.networks import NetworkConfig
from padl.rl.trainer import PPOConfig, SkillTrainer, TrainConfig, make_env


@pytest.fixture(scope="session")
def policies_dir(tmp_path_factory):
    """Untrained tiny policies, saved as padl train runs."""
    root = tmp_path_factory.mktemp("policies")
    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    library = MotionLibrary(load_dataset())
    for task in ("facing", "location", "strike"):
        cfg = TrainConfig(task=task, num_envs=2, ppo=PPOConfig(horizon=4),
                          network=NetworkConfig(discriminator_hidden=(16,)), seed=len(task))
        sim, env = make_env(cfg, library, latents)
        with sim:
            SkillTrainer(env, cfg).save(root / task, {})
    return root


