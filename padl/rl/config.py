"""The training config: every setting of a `padl train` run, grouped as its config.yaml is.

`padl train --show-config` prints it resolved; recipes (`padl.rl.recipe`) hold the keys they set.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from padl.config import config_from_dict
from padl.env.task_env import EnvConfig, TrackingConfig
from padl.env.tasks.tasks import TaskConfig
from padl.errors import PadlError
from padl.motion.variants import VariantConfig
from padl.rl.mirror_act import MirrorConfig
from padl.rl.networks import NetworkConfig
from padl.sim.base import check_physics_settings


@dataclass
class PPOConfig:
    """The PPO update (`ppo:` in a recipe)."""

    horizon: int = 32  # control steps of every environment per rollout
    epochs: int = 4  # passes of the policy over each rollout
    value_epochs: int = 0  # passes of the value network over each rollout, the first ones (0: epochs)
    minibatches: int = 4  # minibatches per pass
    lr: float = 2e-5  # Adam step of the policy and value networks
    clip: float = 0.2  # clipped-surrogate epsilon
    gamma: float = 0.99  # discount
    lam: float = 0.95  # GAE lambda
    value_coef: float = 1.0  # weight of the value loss
    grad_clip: float = 1.0  # global gradient-norm clip of the policy and value networks
    update_threads: int = 0  # torch threads of the update phase (0: one per core); rollouts use 1
    fused_adam: bool = False  # Adam's fused implementation (one kernel over all parameters) for every optimiser
    # the run's first samples in which the policy stays as it is while the value network and the
    # discriminator learn: a warm start from a slim export (fresh value and discriminator) keeps
    # its policy until they have caught up with it
    policy_warmup_samples: int = 0

    def __post_init__(self):
        if self.epochs < 1 or self.minibatches < 1 or self.horizon < 1:
            raise PadlError("ppo.epochs, ppo.minibatches and ppo.horizon must be >= 1")
        if not 0 <= self.value_epochs <= self.epochs:
            raise PadlError(f"ppo.value_epochs must be 0 (all) to ppo.epochs ({self.epochs}), got {self.value_epochs}")
        if self.policy_warmup_samples < 0:
            raise PadlError(f"ppo.policy_warmup_samples must be >= 0, got {self.policy_warmup_samples}")


@dataclass
class DiscriminatorConfig:
    """The joint discriminator's training (`discriminator:`); its size is under `network:`."""

    lr: float = 1e-4  # Adam step
    w_d: float = 0.5  # weight of the policy's transitions among the negatives (1 - w_d: other clips')
    w_gp: float = 5.0  # gradient-penalty weight at the real transitions
    epochs: int = 0  # passes of the discriminator over each rollout, the first ones (0: ppo.epochs)
    gp_fraction: float = 1.0  # share of each minibatch's real transitions the gradient penalty is taken on

    def __post_init__(self):
        if self.epochs < 0:
            raise PadlError(f"discriminator.epochs must be >= 0 (0: ppo.epochs), got {self.epochs}")
        if not 0 < self.gp_fraction <= 1:
            raise PadlError(f"discriminator.gp_fraction must be in (0, 1], got {self.gp_fraction}")


@dataclass
class RewardConfig:
    """r = r_skill + lambda r_task + the tracking reward + alive_bonus (`reward:`)."""

    task_weight_init: float = 3.0  # lambda_0 of the adaptive tasks (location, strike); facing uses 1
    task_weight_gain: float = 0.5  # k_p of the adaptive task weight
    alive_bonus: float = 0.0  # paid on every control step that does not end in a fall (0: the paper)


@dataclass
class PhysicsConfig:
    """The physics settings a run may carry beside `--backend` and `--threads`: those of
    `padl.sim.SimConfig` for the mjx backend (`mujoco_cpu` ignores them)."""

    precision: str = "auto"  # float32 | float64 | auto (float64 for MJX's JAX implementation on a CPU)
    naconmax: int = 0  # mjx:warp: contacts of all environments together (0: 64 per environment)
    njmax: int = 0  # mjx:warp: constraint rows per environment (0: 256)

    def __post_init__(self):
        check_physics_settings(self.precision, self.naconmax, self.njmax)


@dataclass
class TrainConfig:
    """Everything a `padl train` run is made of; saved as its config.yaml, read from recipes."""

    task: str = "skill"  # skill, facing, location or strike
    num_envs: int = 64  # parallel environments
    samples: int = 1_000_000  # control samples to train to
    seed: int = 0  # networks, goals and episode starts
    snapshot_samples: int = 0  # also keep RUN/snapshots/<samples>/ every this many samples (0: off)
    checkpoint_s: float = 300.0  # save the run every this many seconds of training (0: after every iteration)
    # the dataset's clip weights replaced for this run, by clip id ("*": every clip not named)
    clip_weights: dict[str, float] | None = None
    variants: VariantConfig = field(default_factory=VariantConfig)  # the clip variants drawn, and how often
    ppo: PPOConfig = field(default_factory=PPOConfig)
    discriminator: DiscriminatorConfig = field(default_factory=DiscriminatorConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    goal: TaskConfig = field(default_factory=TaskConfig)
    sim: PhysicsConfig = field(default_factory=PhysicsConfig)
    # acting through the character's mirror outside training (padl.rl.mirror_act)
    mirror: MirrorConfig = field(default_factory=MirrorConfig)

    def __post_init__(self):
        if self.snapshot_samples < 0:
            raise PadlError("snapshot_samples must be >= 0 (0: no snapshots)")
        if self.discriminator.epochs > self.ppo.epochs:
            raise PadlError(f"discriminator.epochs ({self.discriminator.epochs}) cannot exceed ppo.epochs ({self.ppo.epochs})")


def train_config_from_saved(saved: dict, where: str = "config.yaml") -> TrainConfig:
    """The TrainConfig of a saved run (its config.yaml's `train:`)."""
    if not isinstance(saved, dict):
        raise PadlError(f"{where}: not a training config")
    return config_from_dict(TrainConfig, saved, f"{where}: train")


def make_run_env(cfg: TrainConfig, library, latents, num_envs: int | None = None, seed: int | None = None,
                 threads: int = 0, backend: str = "mujoco_cpu"):
    """The simulator and task environment `cfg` trains on (`padl.env.task_env.make_env`), with
    `num_envs` and `seed` instead of the config's where given. -> (sim, env)."""
    from padl.env.task_env import make_env

    return make_env(library, latents, task=cfg.task, num_envs=num_envs or cfg.num_envs,
                    seed=cfg.seed if seed is None else seed, env=cfg.env, goal=cfg.goal, tracking=cfg.tracking,
                    clip_weights=cfg.clip_weights, threads=threads, backend=backend, physics=asdict(cfg.sim))
