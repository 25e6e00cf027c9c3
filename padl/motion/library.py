"""Motion library: every clip of a dataset packed into tensors, sampled and
interpolated for reference-state initialisation and discriminator demonstrations.

Interpolation: root position and hinges linearly, root rotation by slerp.
Velocities: finite differences between consecutive frames (the last frame
repeats the one before), interpolated linearly. Body positions by FK, and
demonstration transitions (s, s') by the policy's own observation function.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import default_layout, load_character_model
from padl.character.observation import compute_character_observation, compute_key_points, observation_indices
from padl.character.rotations import (
    matrix_to_quat,
    quat_conj,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_to_exp_map,
)
from padl.errors import PadlError
from padl.motion.contact import lowest_body_points
from padl.motion.dataset import Dataset
from padl.motion.variants import SEPARATOR, VariantConfig, make_variant, parse_variant


@dataclass
class MotionState:
    """Reference states, world frame. qpos (N,38); qvel (N,37) in MuJoCo's convention
    (root angular velocity in the root's body frame); root_ang_vel (N,3) world frame."""

    qpos: Tensor
    qvel: Tensor
    root_lin_vel: Tensor
    root_ang_vel: Tensor

    @property
    def root_pos(self) -> Tensor:
        return self.qpos[:, 0:3]

    @property
    def root_quat(self) -> Tensor:
        return self.qpos[:, 3:7]

    @property
    def dof_pos(self) -> Tensor:
        return self.qpos[:, 7:]

    @property
    def dof_vel(self) -> Tensor:
        return self.qvel[:, 6:]


MAX_HINGE_RATE = 25.0  # rad/s: a cap on reference hinge rates (see `_frame_velocities`)


class MotionLibrary:
    """The dataset's clips and, with `variants`, the variants its entries declare whose kind has a
    weight there (`padl.motion.variants`): after the dataset's clips, in dataset order, with
    library ids `<clip>@<variant>`. `base_of` (C,) gives each library clip's dataset clip (its
    captions and skill latent); a variant's weight is its clip's times its kind's weight."""

    def __init__(self, dataset: Dataset, variants: VariantConfig | None = None):
        if not dataset.clips:
            raise PadlError(f"{dataset.root}: the dataset has no clips")
        self.base_ids = [e.id for e in dataset.clips]
        clips = [dataset.load_clip(e.id) for e in dataset.clips]
        self.clip_ids = list(self.base_ids)
        base_of, factor = list(range(len(clips))), [1.0] * len(clips)
        for b, entry in enumerate(dataset.clips if variants is not None else ()):
            for name in entry.variants:
                weight = variants.weight(parse_variant(name)[0])
                if weight > 0:
                    self.clip_ids.append(f"{entry.id}{SEPARATOR}{name}")
                    clips.append(make_variant(clips[b], name))
                    base_of.append(b)
                    factor.append(weight)
        self.base_of = torch.tensor(base_of)
        self.variant_factor = torch.tensor(factor, dtype=torch.float64)
        self.base_weights = torch.tensor([e.weight for e in dataset.clips], dtype=torch.float64)
        self.fps = torch.tensor([c.fps for c in clips], dtype=torch.float64)
        self.num_frames = torch.tensor([c.num_frames for c in clips])
        self.duration = (self.num_frames - 1).double() / self.fps
        self.start = torch.cumsum(torch.cat((torch.zeros(1, dtype=torch.long), self.num_frames[:-1])), 0)
        self.weights = self.base_weights[self.base_of] * self.variant_factor
        self.loop = torch.tensor([e.loop for e in dataset.clips])[self.base_of]
        self.qpos = torch.cat([torch.as_tensor(c.qpos, dtype=torch.float64) for c in clips])
        self._frame_velocities()
        model = load_character_model()
        self.tree = kinematic_tree(model)
        pos, rot = forward_kinematics(self.qpos, self.tree)
        # how far each frame's body reaches below the floor (0 if it does not)
        low = lowest_body_points(pos, rot)
        self.frame_depth = (-low.amin(dim=1)).clamp(min=0.0)
        # the lowest pelvis height of each clip (after that lift)
        root_height = self.qpos[:, 2] + self.frame_depth
        clip_of_frame = torch.repeat_interleave(torch.arange(len(clips)), self.num_frames)
        self.min_root_height = torch.stack([root_height[clip_of_frame == c].amin() for c in range(len(clips))])
        self.obs_indices = observation_indices(default_layout())

    @property
    def num_clips(self) -> int:
        return len(self.clip_ids)

    @property
    def num_base_clips(self) -> int:
        return len(self.base_ids)

    def index(self, clip_id: str) -> int:
        try:
            return self.clip_ids.index(clip_id)
        except ValueError:
            raise PadlError(f"no clip {clip_id!r} in the motion library") from None

    def sample_only(self, clip_ids: list[str]) -> None:
        """From now on `sample_clips` draws only these clips (uniformly), e.g. to evaluate a
        policy under one skill; the dataset's weights are replaced."""
        chosen = [self.index(c) for c in clip_ids]
        if not chosen:
            raise PadlError("sample_only needs at least one clip")
        self.weights = torch.zeros_like(self.weights)
        self.weights[chosen] = 1.0

    def reweight(self, weights: dict[str, float]) -> None:
        """Replace the dataset's clip weights: clip id -> weight, "*" for every clip not named
        (clips neither named nor covered by "*" keep theirs); variants follow their clips."""
        unknown = sorted(set(weights) - set(self.base_ids) - {"*"})
        if unknown:
            raise PadlError(f"clip_weights names clips the dataset does not have: {', '.join(unknown)}")
        bad = {k: v for k, v in weights.items() if not (isinstance(v, (int, float)) and 0 <= v < float("inf"))}
        if bad:
            raise PadlError(f"clip_weights must be finite numbers >= 0, got {bad}")
        new = self.base_weights.clone()
        if "*" in weights:
            new[:] = float(weights["*"])
        for clip_id, w in weights.items():
            if clip_id != "*":
                new[self.base_ids.index(clip_id)] = float(w)
        if not new.sum() > 0:
            raise PadlError("clip_weights leave every clip at weight 0")
        self.base_weights = new
        self.weights = new[self.base_of] * self.variant_factor

    def _frame_velocities(self) -> None:
        """Per-frame velocities by forward differences inside each clip."""
        q = self.qpos
        last = self.start + self.num_frames - 1
        prv, nxt = torch.arange(len(q)), torch.arange(1, len(q) + 1)
        prv[last], nxt[last] = last - 1, last  # the last frame repeats the one before
        fps = torch.repeat_interleave(self.fps, self.num_frames)[:, None]
        a, b = q[prv], q[nxt]
        self.lin_vel = (b[:, 0:3] - a[:, 0:3]) * fps
        dq = quat_mul(quat_normalize(b[:, 3:7]), quat_conj(quat_normalize(a[:, 3:7])))
        self.ang_vel = quat_to_exp_map(dq) * fps  # world frame
        # hinge angles of a 3-DoF joint can jump between equivalent x-y-z decompositions (or at a
        # clamped limit) from one frame to the next; such a jump is no motion, so rates are capped
        # at what a human joint reaches (70 of the 2007 built-in frames had up to 191 rad/s, and
        # reference-state starts from them made MuJoCo restart the simulation)
        self.dof_vel = ((b[:, 7:] - a[:, 7:]) * fps).clamp(-MAX_HINGE_RATE, MAX_HINGE_RATE)

    # --- sampling -----------------------------------------------------------
    def sample_clips(self, n: int, generator: torch.Generator | None = None) -> Tensor:
        """(n,) clip indices drawn with the dataset's weights."""
        return torch.multinomial(self.weights, n, replacement=True, generator=generator)

    def other_clips(self, clips: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """(N,) for each of `clips` a dataset clip other than its own, uniform over the others
        (needs two dataset clips; a clip's variants are never another's: they share its z)."""
        n = self.num_base_clips
        return (self.base_of[clips] + torch.randint(1, n, clips.shape, generator=generator)) % n

    def phase(self, clips: Tensor, times: Tensor) -> tuple[Tensor, Tensor]:
        """Episode times (N,) in seconds as times inside `clips` (looping clips wrap) and (N,)
        bool: still inside the clip (always for looping clips; False past a one-shot clip's end)."""
        duration, loop = self.duration[clips], self.loop[clips]
        t = torch.where(loop, torch.remainder(times, duration.clamp(min=1e-6)), times)
        return t, loop | (t <= duration)

    def sample_times(self, clips: Tensor, generator: torch.Generator | None = None, end_margin: float = 0.0) -> Tensor:
        """(n,) times uniform in [0, duration - end_margin] of each clip (seconds)."""
        span = (self.duration[clips] - end_margin).clamp(min=0.0)
        return torch.rand(len(clips), generator=generator, dtype=torch.float64) * span

    # --- states ---------------------------------------------------------------
    def state(self, clips: Tensor, times: Tensor) -> MotionState:
        """Interpolated reference states of clips (N,) at times (N,) in seconds (clamped to the clip)."""
        clips = torch.as_tensor(clips, dtype=torch.long)
        t = torch.as_tensor(times, dtype=torch.float64).clamp(min=0.0)
        t = torch.minimum(t, self.duration[clips])
        pos = t * self.fps[clips]
        f0 = pos.floor().long().clamp(max=(self.num_frames[clips] - 1))
        f1 = torch.minimum(f0 + 1, self.num_frames[clips] - 1)
        alpha = (pos - f0.double()).clamp(0.0, 1.0)
        i0, i1 = self.start[clips] + f0, self.start[clips] + f1
        a = alpha[:, None]
        q0, q1 = self.qpos[i0], self.qpos[i1]
        qpos = torch.cat(
            ((1 - a) * q0[:, 0:3] + a * q1[:, 0:3], quat_slerp(q0[:, 3:7], q1[:, 3:7], alpha),
             (1 - a) * q0[:, 7:] + a * q1[:, 7:]),
            dim=1,
        )
        lin = (1 - a) * self.lin_vel[i0] + a * self.lin_vel[i1]
        ang = (1 - a) * self.ang_vel[i0] + a * self.ang_vel[i1]
        dof_vel = (1 - a) * self.dof_vel[i0] + a * self.dof_vel[i1]
        ang_body = quat_rotate(quat_conj(qpos[:, 3:7]), ang)
        qvel = torch.cat((lin, ang_body, dof_vel), dim=1)
        return MotionState(qpos=qpos, qvel=qvel, root_lin_vel=lin, root_ang_vel=ang)

    def body_poses(self, state: MotionState) -> tuple[Tensor, Tensor]:
        """FK: body positions (N,17,3) and quaternions (N,17,4)."""
        pos, rot = forward_kinematics(state.qpos, self.tree)
        return pos, matrix_to_quat(rot)

    def observations(self, state: MotionState) -> Tensor:
        """The policy's observation of reference states. (N, 140) float32."""
        pos, quat = self.body_poses(state)
        idx = self.obs_indices
        key = compute_key_points(pos, quat, idx.key_bodies, idx.key_offsets.to(pos.dtype))
        return compute_character_observation(
            state.root_pos, state.root_quat, state.root_lin_vel, state.root_ang_vel,
            state.dof_pos, state.dof_vel, key, idx,
        ).float()

    def demo_transitions(
        self, clips: Tensor, dt: float, generator: torch.Generator | None = None, times: Tensor | None = None
    ) -> tuple[Tensor, Tensor]:
        """Demonstration transitions (s, s') of the given clips, s' taken dt seconds after s:
        two (N, 140) observation batches. Times are sampled so that t + dt stays in the clip."""
        clips = torch.as_tensor(clips, dtype=torch.long)
        if times is None:
            times = self.sample_times(clips, generator, end_margin=dt)
        return self.observations(self.state(clips, times)), self.observations(self.state(clips, times + dt))

    def demo_table(self, dt: float) -> tuple[Tensor, Tensor, Tensor]:
        """Observations of every clip on a grid of step dt, computed once and cached:
        obs (M, 140), first row of each clip (C,), rows per clip (C,)."""
        key = round(dt, 9)
        cache = self.__dict__.setdefault("_demo_tables", {})
        if key not in cache:
            rows, counts = [], []
            for c in range(self.num_clips):
                times = torch.arange(0.0, float(self.duration[c]) + 1e-9, dt, dtype=torch.float64)
                rows.append(self.observations(self.state(torch.full((len(times),), c), times)))
                counts.append(len(times))
            count = torch.tensor(counts)
            start = torch.cumsum(torch.cat((torch.zeros(1, dtype=torch.long), count[:-1])), 0)
            cache[key] = (torch.cat(rows), start, count)
        return cache[key]

    def sample_demo_transitions(self, clips: Tensor, dt: float, generator: torch.Generator | None = None
                                ) -> tuple[Tensor, Tensor]:
        """Like `demo_transitions`, with times on the cached grid of step dt (no kinematics
        at call time). clips (N,) -> s, s' (N, 140)."""
        obs, start, count = self.demo_table(dt)
        clips = torch.as_tensor(clips, dtype=torch.long)
        span = (count[clips] - 1).clamp(min=1)
        k = (torch.rand(len(clips), generator=generator) * span).long().clamp(max=span - 1)
        row = start[clips] + k
        nxt = torch.minimum(row + 1, start[clips] + count[clips] - 1)
        return obs[row], obs[nxt]

    def reference_state_init(
        self, n: int, generator: torch.Generator | None = None, clips: Tensor | None = None
    ) -> tuple[Tensor, Tensor, MotionState]:
        """Reference-state initialisation: clips (n,) (sampled by weight unless given), times (n,),
        and their states (qpos, qvel ready for `Simulator.reset`). A state whose body dips
        below the floor (the get-up clips do) is lifted until its lowest point touches it:
        starting a simulation inside the floor makes it explode."""
        clips = self.sample_clips(n, generator) if clips is None else torch.as_tensor(clips, dtype=torch.long)
        times = self.sample_times(clips, generator)
        state = self.state(clips, times)
        # the deeper of the two frames around each time: no kinematics per call
        f0 = (times * self.fps[clips]).floor().long().clamp(max=self.num_frames[clips] - 1)
        f1 = torch.minimum(f0 + 1, self.num_frames[clips] - 1)
        state.qpos[:, 2] += torch.maximum(self.frame_depth[self.start[clips] + f0], self.frame_depth[self.start[clips] + f1])
        return clips, times, state
