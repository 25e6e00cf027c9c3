import os

import numpy as np
import pytest
import torch

os.environ.setdefault("MUJOCO_GL", "osmesa")
torch.set_num_threads(1)


def _has(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


_MJX = pytest.param("mjx", marks=pytest.mark.skipif(not _has("jax"), reason="no mjx extra"))
_WARP = pytest.param("mjx:warp", marks=pytest.mark.skipif(not _has("warp"), reason="no warp extra"))


@pytest.fixture(params=["mujoco_cpu", _MJX, _WARP])
def sim_backend(request) -> str:
    """Each physics backend in turn (environment tests run on all three; mjx ones use 4
    environments of the block-free scene where they can, so they share one compiled step)."""
    return request.param


@pytest.fixture(params=["mujoco_cpu", _MJX])
def bench_backend(request) -> str:
    """The C engine and MJX's JAX implementation, for the `padl bench` commands (their
    --backend plumbing is the same for mjx:warp, whose own CLI test is in tests/sim)."""
    return request.param


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def random_character_qpos(rng: np.random.Generator, n: int, model) -> np.ndarray:
    """n random character poses inside the joint limits, root anywhere, any orientation."""
    from padl.character.layout import QPOS_SIZE

    q = np.zeros((n, QPOS_SIZE))
    q[:, :3] = rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    ranges = model.jnt_range[1 : 1 + QPOS_SIZE - 7]
    q[:, 7:] = rng.uniform(ranges[:, 0], ranges[:, 1], size=(n, QPOS_SIZE - 7))
    return q


@pytest.fixture(scope="session")
def policies_dir(tmp_path_factory):
    """Untrained tiny policies (skill, facing, location, strike), saved as `padl train` runs."""
    root = tmp_path_factory.mktemp("policies")
    from padl.checkpoint import read_checkpoint
    from padl.embedding.space import default_checkpoint_dir
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary
    from padl.rl.config import PPOConfig, TrainConfig, make_run_env
    from padl.rl.networks import NetworkConfig
    from padl.rl.run_checkpoint import save_run
    from padl.rl.trainer import Trainer

    latents = read_checkpoint(default_checkpoint_dir())[1]["clip_latents"]
    library = MotionLibrary(load_dataset())
    for task in ("skill", "facing", "location", "strike"):
        cfg = TrainConfig(task=task, num_envs=2, ppo=PPOConfig(horizon=4),
                          network=NetworkConfig(discriminator_hidden=(16,)), seed=len(task))
        sim, env = make_run_env(cfg, library, latents)
        with sim:
            save_run(root / task, Trainer(env, cfg), {}, [])
    return root


