"""What does a run's discriminator reward? Skill reward of demo transitions, of
simulated motion that follows the clip, and of the policy's own.

    python benchmarks/discriminator_check.py RUN_DIR [--seconds 1] [--num-envs 64] [--seed 0]

64 environments start from random states of their clips (rsi_prob = 1). With z =
each environment's clip, the run's discriminator scores (r_skill = -log(1 - D)):
  - demo, own clip: transitions of that clip (the discriminator's positives);
  - demo, other clip: transitions of another clip (negatives);
  - PD toward the reference: simulated control steps whose PD targets are the clip's
    next pose (open-loop tracking: simulated, not kinematic, motion that follows the
    clip until it falls), mean over the first step and over `--seconds`;
  - policy: the policy's mean action from the same states, likewise.
Means over `--seconds` count the steps of episodes still up (and inside their clip,
for clips that do not loop). If "PD toward the reference" scores like the demo, the
discriminator does not tell simulated from kinematic motion, and a low policy score
is the policy's motion.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from padl.env.observations import observe_state
from padl.rl.discriminator import skill_reward
from padl.rl.evaluate import open_trained_run


@torch.no_grad()
def check(run: Path, seconds: float, num_envs: int, seed: int) -> dict:
    sim, env, trainer = open_trained_run(run, num_envs, seed, rsi_prob=1.0)
    with sim:
        lib, dt = env.library, sim.control_dt
        clips = env.clips.clone()
        z = env.clip_latents[clips]

        def rewards(s, s2):
            return skill_reward(trainer.disc(trainer.disc_norm(s), trainer.disc_norm(s2), z))

        out = {"run": str(run),
               "demo_own_clip": round(float(rewards(*lib.sample_demo_transitions(clips, dt, env.generator)).mean()), 4)}
        other = lib.other_clips(clips, env.generator)
        out["demo_other_clip"] = round(float(rewards(*lib.sample_demo_transitions(other, dt, env.generator)).mean()), 4)
        saved = sim.save_physics_state()
        for name in ("pd_toward_reference", "policy"):
            sim.restore_physics_state(saved)
            env.steps.zero_()
            start = sim.get_state()
            obs = env._policy_obs(observe_state(start, env.obs_indices), start)
            up = torch.ones(len(clips), dtype=torch.bool)
            first, total, count = 0.0, 0.0, 0
            for k in range(round(seconds / dt)):
                t, inside = lib.phase(clips, env.ref_start + (k + 1) * dt)  # lib.state clamps past a clip's end
                if name == "policy":
                    step = env.step(trainer.policy.distribution(trainer.obs_norm(obs)).mean)
                    s, s2, fell, obs = step.char_obs_prev, step.char_obs_next, step.terminated, step.obs
                else:
                    s = observe_state(sim.get_state(), env.obs_indices)
                    sim.step(lib.state(clips, t).qpos[:, 7:].float())
                    state = sim.get_state()
                    s2 = observe_state(state, env.obs_indices)
                    fell = env.fallen(state, clips)
                r = rewards(s, s2)
                if k == 0:
                    first = float(r.mean())
                up &= ~fell
                counted = up & inside
                total += float(r[counted].sum())
                count += int(counted.sum())
            out[name] = round(first, 4)
            out[f"{name}_{seconds:g}s"] = round(total / max(count, 1), 4)
            out[f"{name}_up_{seconds:g}s"] = round(float(up.float().mean()), 4)
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run", type=Path)
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(json.dumps(check(args.run, args.seconds, args.num_envs, args.seed)))


if __name__ == "__main__":
    main()
