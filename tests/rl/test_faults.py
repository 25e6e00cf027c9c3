"""Simulation faults in a running trainer: environments whose state turns NaN, inf or explodes
are reset and counted, and their transitions reach no normaliser, PPO or discriminator."""

import math

import torch

from padl.rl.config import PPOConfig, TrainConfig, make_run_env
from padl.rl.networks import NetworkConfig
from padl.rl.trainer import Trainer


class FaultySimulator:
    """A simulator whose read-out breaks chosen environments at chosen steps (as a broken
    engine or backend might): `faults` maps a step number to {env: kind}, kind nan, inf or burst."""

    def __init__(self, sim, faults: dict[int, dict[int, str]]):
        self._sim, self._faults, self.steps = sim, faults, 0

    def __getattr__(self, name):
        return getattr(self._sim, name)

    def step(self, pd_targets):
        self._sim.step(pd_targets)
        self.steps += 1
        self._fresh = True

    def get_state(self):
        state = self._sim.get_state()
        if not getattr(self, "_fresh", False):  # only the read-out right after a step (not after resets)
            return state
        self._fresh = False
        for env, kind in self._faults.get(self.steps, {}).items():
            state.dof_vel = state.dof_vel.clone()
            state.root_pos = state.root_pos.clone()
            if kind == "nan":
                state.dof_vel[env, 3] = math.nan
                if state.character_obs is not None:  # a backend's own observation breaks with it
                    state.character_obs = state.character_obs.clone()
                    state.character_obs[env, 40] = math.nan
            elif kind == "inf":
                state.root_pos[env, 0] = math.inf
            else:  # an explosion the engine did not catch
                state.dof_vel[env, 7] = 5e4
        return state


def test_faulted_environments_are_reset_counted_and_masked(sim_backend):
    from padl.embedding.space import load_clip_latents
    from padl.motion.dataset import load_dataset
    from padl.motion.library import MotionLibrary

    cfg = TrainConfig(task="skill", num_envs=4, ppo=PPOConfig(horizon=8, minibatches=2, epochs=1),
                      network=NetworkConfig(discriminator_hidden=(16,)), seed=5)
    library = MotionLibrary(load_dataset())
    sim, env = make_run_env(cfg, library, load_clip_latents(None, library.clip_ids), backend=sim_backend)
    with sim:
        faults = {3: {1: "nan"}, 5: {0: "inf", 2: "burst"}, 12: {3: "nan"}}
        env.sim = FaultySimulator(sim, faults)
        trainer = Trainer(env, cfg)
        counts = []
        for _ in range(2):  # 2 rollouts of 8 steps: the faults at steps 3, 5 and 12
            disc_before = float(trainer.disc_norm.count)
            batch = trainer.rollout()
            counts.append(batch["physics_restarts"])
            assert torch.isfinite(batch["obs"]).all() and torch.isfinite(batch["adv"]).all()
            assert len(batch["obs"]) == len(batch["s"]) == 4 * 8 - counts[-1]  # the void rows are gone
            assert float(trainer.disc_norm.count) - disc_before == 4 * 8 - counts[-1]
            trainer.update(batch)
        assert counts == [3, 1]
        for module in (trainer.policy, trainer.value, trainer.disc, trainer.obs_norm, trainer.disc_norm):
            assert all(torch.isfinite(p).all() for p in module.state_dict().values())
        row = trainer.history_row(batch, {})
        assert row["physics_restarts"] == 1
        assert torch.isfinite(trainer.obs).all()  # the faulted environments started again
