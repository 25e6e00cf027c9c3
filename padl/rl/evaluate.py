"""Evaluation of a trained policy: success, return, episode length, falls."""

from __future__ import annotations

from pathlib import Path

import torch

from padl.config import config_from_dict
from padl.embedding.checkpoint import read_checkpoint
from padl.embedding.space import default_checkpoint_dir
from padl.env.skill_env import SkillEnv
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.discriminator import skill_reward
from padl.rl.trainer import SkillTrainer, TrainConfig
from padl.sim import SimConfig, make_simulator


@torch.no_grad()
def evaluate_task(checkpoint: Path, episodes: int = 32, seed: int = 0, embedding: Path | None = None,
                  dataset: Path | None = None) -> dict:
    """Run the policy's mean action for `episodes` episodes (the first one of each of up to
    32 parallel environments, then the next ones). Skill task: success = no fall in the episode."""
    config, tensors, _ = read_checkpoint(checkpoint)
    if "train" not in config:
        raise PadlError(f"{checkpoint}: not a policy checkpoint")
    cfg = config_from_dict(TrainConfig, config["train"])
    if cfg.task != "skill":
        raise PadlError(f"evaluating the {cfg.task} task is not implemented yet")
    latents = read_checkpoint(embedding or default_checkpoint_dir())[1]["clip_latents"]
    library = MotionLibrary(load_dataset(dataset))
    n = min(episodes, 32)
    torch.manual_seed(seed)
    with make_simulator(SimConfig(num_envs=n)) as sim:
        env = SkillEnv(sim, library, latents, cfg.env, torch.Generator().manual_seed(seed))
        trainer = SkillTrainer(env, cfg)
        for name, module in (("policy", trainer.policy), ("discriminator", trainer.disc),
                             ("obs_norm", trainer.obs_norm), ("disc_norm", trainer.disc_norm)):
            module.load_state_dict(tensors[name])
        obs = env.reset()
        returns, lengths = torch.zeros(n), torch.zeros(n)
        done_returns, done_lengths, falls = [], [], []
        while len(done_returns) < episodes:
            actions = trainer.policy.distribution(trainer.obs_norm(obs)).mean
            step = env.step(actions)
            r = skill_reward(trainer.disc(trainer.disc_norm(step.char_obs_prev), trainer.disc_norm(step.char_obs_next),
                                          step.latents))
            returns += r
            lengths += 1
            for i in (step.terminated | step.truncated).nonzero()[:, 0].tolist():
                if len(done_returns) < episodes:
                    done_returns.append(float(returns[i]))
                    done_lengths.append(float(lengths[i]) * sim.control_dt)
                    falls.append(bool(step.terminated[i]))
                returns[i] = lengths[i] = 0
            obs = step.obs
    fall_rate = sum(falls) / episodes
    return {
        "task": cfg.task,
        "episodes": episodes,
        "success_rate": round(1.0 - fall_rate, 4),
        "mean_return": round(sum(done_returns) / episodes, 4),
        "mean_episode_s": round(sum(done_lengths) / episodes, 4),
        "fall_rate": round(fall_rate, 4),
    }
