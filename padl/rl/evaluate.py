"""Evaluation of a trained policy under stated conditions: success, return, episode length,
falls, and for the block tasks the distances to the block.

Conditions (`EvalConditions`, the flags of `padl eval task`): where episodes start (standing,
a reference state of their clip, or as the run was trained), the skill (the clips' own z, or
one skill command's text latent for every episode, as `padl play` conditions its policies),
which clips supply the starts, the block distances and any other goal setting. Blocks are
placed in any direction whatever the run's training curriculum.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import torch

from padl.config import apply_overrides
from padl.embedding.space import SkillSpace, load_clip_latents
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.library import MotionLibrary
from padl.rl.config import make_run_env
from padl.rl.mirror_act import MIRROR_SIDES
from padl.rl.policy import LoadedPolicy, load_policy

STARTS = ("standing", "reference")


@dataclass
class EvalConditions:
    start: str | None = None  # standing | reference | None: the run's own share of reference starts
    skill_text: str | None = None  # every episode's z = this command's text latent (None: the clips')
    clips: list[str] = field(default_factory=list)  # episodes play only these clips (empty: all, by weight)
    distance: tuple[float, float] | None = None  # block distance range (m), location and strike
    goal: list[str] = field(default_factory=list)  # KEY=VALUE overrides of the goal config
    mirror: str | None = None  # off | left | right: acting through the mirror (None: as the checkpoint says)

    def __post_init__(self):
        if self.start is not None and self.start not in STARTS:
            raise PadlError(f"--start must be standing or reference, got {self.start!r}")
        if self.skill_text is not None and not self.skill_text.strip():
            raise PadlError("--skill-text is empty")
        if self.distance is not None:
            lo, hi = self.distance
            if not (0 <= lo <= hi < float("inf")):
                raise PadlError(f"--distance takes MIN MAX with 0 <= MIN <= MAX, got {lo} {hi}")
        if self.mirror is not None and self.mirror not in MIRROR_SIDES:
            raise PadlError(f"--mirror must be one of {', '.join(MIRROR_SIDES)}, got {self.mirror!r}")

    def to_json(self) -> dict:
        return {"start": self.start or "as trained", "skill_text": self.skill_text, "clips": list(self.clips),
                "distance": list(self.distance) if self.distance else None, "goal": list(self.goal),
                "mirror": self.mirror or "as saved"}


def condition_on_latent(env, latent: torch.Tensor) -> None:
    """Give every clip the z `latent` (D,) (e.g. a skill command's text latent, as `padl play`
    conditions its policies) from the next reset on; the clips keep their starts and fall
    thresholds."""
    if latent.shape != (env.latent_dim,):
        raise PadlError(f"latent of shape {tuple(latent.shape)}, the policy's z has {env.latent_dim}")
    env.clip_latents = latent.float().expand_as(env.clip_latents).clone()


def open_env(loaded: LoadedPolicy, conditions: EvalConditions, num_envs: int, seed: int,
             embedding: Path | None = None, dataset: Path | None = None, threads: int = 0,
             backend: str = "mujoco_cpu"):
    """The policy's task environment under `conditions`. -> (sim, env); close `sim` when done."""
    cfg = loaded.cfg
    if conditions.start is not None:
        cfg.env.rsi_prob = 1.0 if conditions.start == "reference" else 0.0
    # a training curriculum's narrower block directions are not the task: measure on all of them
    cfg.goal.block_angle_deg, cfg.goal.block_angle_curriculum_samples = 180.0, 0
    if conditions.distance is not None:
        if cfg.task not in ("location", "strike"):
            raise PadlError(f"--distance places blocks; the {cfg.task} task has none")
        cfg.goal.min_distance, cfg.goal.max_distance = map(float, conditions.distance)
    if conditions.goal:
        cfg.goal = apply_overrides(cfg.goal, conditions.goal)
    library = MotionLibrary(load_dataset(dataset))
    latents = load_clip_latents(embedding, library.clip_ids)
    sim, env = make_run_env(cfg, library, latents, num_envs=num_envs, seed=seed, threads=threads, backend=backend)
    try:
        if conditions.clips:
            env.library.sample_only(conditions.clips)
        if conditions.skill_text is not None:
            condition_on_latent(env, SkillSpace.load(embedding).encode_text([conditions.skill_text])[0])
    except BaseException:
        sim.close()
        raise
    return sim, env


def _rate(outcomes: list[bool]) -> float | None:
    return round(sum(outcomes) / len(outcomes), 4) if outcomes else None


def round_seed(seed: int, round_index: int) -> int:
    """The generator seed of an evaluation's round 1, 2, ... (round 0 plays the seed itself)."""
    return (seed * 1_000_003 + round_index) % 2**63


@torch.no_grad()
def evaluate_task(checkpoint: Path, episodes: int = 32, seed: int = 0, conditions: EvalConditions | None = None,
                  embedding: Path | None = None, dataset: Path | None = None, threads: int = 0,
                  device: torch.device | str = "cpu", backend: str = "mujoco_cpu") -> dict:
    """Run the policy's mean action for `episodes` episodes on up to 32 parallel environments.
    Success: skill = no fall; facing = heading error < 15 degrees at the episode's end;
    location = pelvis within 1 m of the target at any time; strike = the block tipped. Returns:
    r_skill + lambda r_task summed over an episode where the checkpoint holds its discriminator
    (`"returns": "skill+task"`; the skill reward is D(s, s', z) for the z the episode played),
    else r_task alone (`"returns": "task"`, a slim export). Block tasks add the mean distance to
    the block at the start and the mean closest distance reached (m), and the mean approach
    speed: the pelvis's ground velocity toward the block, per episode then over episodes (a
    character walking in circles moves at its speed but approaches at ~0). Tasks with a target
    (facing, location, strike) add `by_side`: episodes and success rate by the target's bearing
    at the episode's start (`padl.env.tasks.tasks.bearing_side`: ahead, left, right, behind)."""
    from padl.env.tasks.rewards import compute_heading_velocity_terms
    from padl.env.tasks.tasks import SIDES, bearing_side

    conditions = conditions or EvalConditions()
    loaded = load_policy(checkpoint, device)
    if conditions.mirror is not None:
        loaded.cfg.mirror.side = conditions.mirror
    mirrored = loaded.cfg.mirror.side != "off"
    n = min(episodes, 32)
    sim, env = open_env(loaded, conditions, n, seed, embedding, dataset, threads, backend)
    block_task = env.task.num_blocks > 0
    with_skill = loaded.discriminator is not None
    if env.obs_size != loaded.obs_norm.mean.numel():
        sim.close()
        raise PadlError(f"{checkpoint}: the policy takes {loaded.obs_norm.mean.numel()} inputs, the {loaded.task} "
                        f"task with this embedding gives {env.obs_size}")
    with sim:
        done_returns, done_lengths, falls, successes = [], [], [], []
        start_dist, closest_dist, approach_speed, sides = [], [], [], []
        obs = env.reset()
        rounds = 0
        while len(done_returns) < episodes:
            # one round: every environment's next episode counts once, however long it runs
            # (counting episodes as they end would favour the short ones)
            want = min(n, episodes - len(done_returns))
            if done_returns:
                # each round's starts and goals from the seed and the round alone: the episodes
                # restarted within the round before drew from the same generator, as many as the
                # policy fell or finished, so two policies would otherwise meet other goals
                rounds += 1
                env.generator.manual_seed(round_seed(seed, rounds))
                obs = env.reset()
            returns, lengths = torch.zeros(n), torch.zeros(n)
            reached = torch.zeros(n, dtype=torch.bool)
            approach = torch.zeros(n)
            open_ = torch.arange(n) < want  # episodes of this round still running
            first = closest = env.task.distance(sim.get_state()) if block_task else None
            bearing = env.task.target_bearing_deg(sim.get_state())
            fresh = torch.ones(n, dtype=torch.bool)
            while open_.any():
                step = env.step(loaded.act_on(obs, sim.get_state(), fresh) if mirrored else loaded.act(obs))
                fresh = step.terminated | step.truncated  # restarted: their next episode starts afresh
                r = loaded.task_weight * step.task_reward if with_skill else step.task_reward
                if with_skill:
                    r = r + loaded.skill_reward(step.char_obs_prev, step.char_obs_next, step.latents)
                returns += r
                lengths += 1
                reached |= step.success
                if block_task:
                    closest = torch.minimum(closest, env.task.distance(step.state))
                    st = step.state
                    approach += compute_heading_velocity_terms(st.root_pos[:, :2], st.root_lin_vel[:, :2],
                                                               st.object_pos[:, 0, :2])[1]
                for i in ((step.terminated | step.truncated) & open_).nonzero()[:, 0].tolist():
                    fell = bool(step.fell[i] | step.unstable[i])  # a physics restart is no success either
                    done_returns.append(float(returns[i]))
                    done_lengths.append(float(lengths[i]) * sim.control_dt)
                    falls.append(fell)
                    if loaded.task == "skill":
                        successes.append(not fell)
                    elif loaded.task == "facing":
                        successes.append(bool(step.success[i]))
                    else:
                        successes.append(bool(reached[i]))
                    open_[i] = False
                    if bearing is not None:
                        sides.append((bearing_side(float(bearing[i])), successes[-1]))
                    if block_task:
                        start_dist.append(float(first[i]))
                        closest_dist.append(float(closest[i]))
                        approach_speed.append(float(approach[i] / lengths[i]))
                obs = step.obs
    out = {
        "task": loaded.task,
        "episodes": episodes,
        "success_rate": round(sum(successes) / episodes, 4),
        "mean_return": round(sum(done_returns) / episodes, 4),
        "mean_episode_s": round(sum(done_lengths) / episodes, 4),
        "fall_rate": round(sum(falls) / episodes, 4),
        "returns": "skill+task" if with_skill else "task",
        "seed": seed,
        "mirror": loaded.cfg.mirror.side,
        "conditions": conditions.to_json(),
    }
    if sides:  # by the target's bearing at the episode's start
        out["by_side"] = {side: {"episodes": sum(1 for s, _ in sides if s == side),
                                 "success_rate": _rate([ok for s, ok in sides if s == side])} for side in SIDES}
    if block_task:
        out["mean_start_distance_m"] = round(sum(start_dist) / episodes, 3)
        out["mean_closest_distance_m"] = round(sum(closest_dist) / episodes, 3)
        out["mean_approach_speed_mps"] = round(sum(approach_speed) / episodes, 3)
    return out
