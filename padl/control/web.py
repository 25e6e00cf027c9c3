"""`padl serve`: the simulated character and blocks live in the browser (viser), driven by
two text boxes (task command, skill command) that take effect at the next control step.

The camera follows the character (a checkbox gives a fixed view), the target block is
outlined, and a status line shows the parser's reading (or why it did not understand), the
plan step running, and "done" or "fell" as they happen. A scene can be chosen from the page:
the ring turned by a seed, or a scene file (padl's own, or the one `--scene` named).

One thread simulates and drives the character at real time (30 Hz control) and
moves the scene's nodes; viser's callbacks (its own threads) only change the
controller's commands, or swap in a new scene, under a lock.
"""

from __future__ import annotations

import gc
import html
import re
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import torch

from padl.character.layout import BODY_NAMES
from padl.control.parser import MAX_COMMAND_CHARS, plan_clauses
from padl.control.play import (
    DEFAULT_LIMIT_S,
    build_controller,
    command_done,
    fallen,
    load_controller_parts,
    ring_angle,
    stand_at_origin,
)
from padl.control.scene_file import Scene, load_scene, ring_scene, shipped_scenes
from padl.env.humanoid_env import non_foot_mask
from padl.errors import PadlError
from padl.sim.base import SimState
from padl.sim.scene import BLOCK_COLOURS, block_body_name


def _md_escape(text: str) -> str:
    """User text shown in the status markdown: no HTML, no markdown syntax (viser renders raw HTML)."""
    return re.sub(r"([\\`*_{}\[\]()#+\-.!|>~])", r"\\\1", html.escape(text, quote=True))


def _rgb255(rgba) -> tuple[int, int, int]:
    return tuple(int(round(255 * float(c))) for c in rgba[:3])


def _add_geom(scene, name: str, model: mujoco.MjModel, g: int) -> None:
    """One MuJoCo geom as viser primitives, in its body's frame (capsule = cylinder + 2 spheres)."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    mat = int(model.geom_matid[g])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
    colour, pos, quat = _rgb255(rgba), tuple(model.geom_pos[g]), tuple(model.geom_quat[g])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        scene.add_icosphere(name, radius=float(size[0]), color=colour, position=pos, wxyz=quat)
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        scene.add_box(name, color=colour, dimensions=tuple(2 * size), position=pos, wxyz=quat)
    elif kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        scene.add_frame(name, show_axes=False, position=pos, wxyz=quat)
        scene.add_cylinder(f"{name}/body", radius=float(size[0]), height=float(2 * size[1]), color=colour)
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            for end, z in (("a", size[1]), ("b", -size[1])):
                scene.add_icosphere(f"{name}/{end}", radius=float(size[0]), color=colour, position=(0.0, 0.0, float(z)))


RING = "ring (turned by the seed)"
FOLLOW_EVERY = 3  # control steps between camera moves (10 Hz)
CAMERA_OFFSET = (4.0, -4.0, 1.7)  # the first view: from the front-left and above, as padl render
LOOK_HEIGHT = 0.8  # m: the followed point's height (about the pelvis)
HIGHLIGHT_COLOUR = (255, 230, 0)


class WebViewer:
    """The live viewer: `start()` begins the simulation thread, `close()` ends everything."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, policies_dir: Path | None = None,
                 parser: str = "minilm", embedding: Path | None = None, device: str = "cpu",
                 backend: str = "mujoco_cpu", scene: Scene | None = None, routing: bool = True,
                 scene_file: Path | None = None):
        import viser

        self._parts = load_controller_parts(policies_dir, parser, embedding, device)
        self._backend, self._routing = backend, routing
        # the scenes the page offers: the ring, padl's scene files, and the one given (if any)
        self.scene_files: dict[str, Path] = dict(shipped_scenes())
        if scene_file is not None:
            self.scene_files[str(scene_file)] = Path(scene_file)
        self.controller = build_controller(self._parts, scene or ring_scene(0.0), backend, routing)
        gc.freeze()  # as make_controller does: no full collection over MiniLM's objects mid-command
        self.scene = self.controller.scene
        self.sim, self.parser = self.controller.sim, self.controller.parser
        self._non_foot = non_foot_mask(self.sim.layout)
        self._lock = threading.Lock()  # the simulation, the controller's commands and the scene
        self._edit_lock = threading.Lock()  # one text-box edit at a time, each applying the box's latest value
        self._stop = threading.Event()
        self.paused = False
        self.steps = 0
        self.busy_s = 0.0  # time spent simulating, driving and updating the scene (for benchmarks)
        self.status = "Type a task command (e.g. *knock over the blue block*) and a skill command."
        self.notes: list[str] = []  # commands not understood since the last reading, with what was kept
        self.outcome: str | None = None  # "done" or "fell" for the command running, once it happened
        self.outcome_s: float | None = None
        self.target: str | None = None  # the block outlined
        # a compound task command's steps (their task commands), the step now and its control steps so far
        self.plan: list[str] = []
        self.plan_step = 0
        self._step_ticks = 0
        self._command_ticks = 0  # control steps since the task or skill last changed
        self._follow: dict[int, np.ndarray] = {}  # page -> the camera's offset from the followed point

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        camera = getattr(self.server, "initial_camera", None)
        if camera is not None:  # look at the character from the front-left, as padl render does
            start = (*self.scene.start_xy, LOOK_HEIGHT)
            camera.look_at = start
            camera.position = tuple(a + b for a, b in zip(start, CAMERA_OFFSET))
        scene_api = self.server.scene
        scene_api.add_grid("/floor", width=60.0, height=60.0, cell_size=1.0)
        model = self.sim.model
        self.character_node = scene_api.add_frame("/character", show_axes=False)
        self._body_nodes = []
        for b, body in enumerate(BODY_NAMES):
            self._body_nodes.append(scene_api.add_frame(f"/character/{body}", show_axes=False))
            for g in np.flatnonzero(model.geom_bodyid == b + 1):
                _add_geom(scene_api, f"/character/{body}/g{g}", model, int(g))
        self._block_nodes: list = []
        self._highlights: dict[str, object] = {}
        self._add_blocks()

        gui = self.server.gui
        self.task_box = gui.add_text("Task command", "", hint=f"at most {MAX_COMMAND_CHARS} characters")
        self.skill_box = gui.add_text("Skill command", "", hint="e.g. jog forward")
        self.status_md = gui.add_markdown(self.status)
        self.pause_button = gui.add_button("Pause")
        self.reset_button = gui.add_button("Reset")
        self.follow_box = gui.add_checkbox("Follow the character", True, hint="off: a fixed view")
        self.scene_dropdown = gui.add_dropdown("Scene", [RING, *self.scene_files],
                                               initial_value=str(scene_file) if scene_file is not None else RING)
        self.seed_box = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1, hint="turns the ring")
        self.scene_button = gui.add_button("New scene")
        self.task_box.on_update(lambda _: self._edited("task"))
        self.skill_box.on_update(lambda _: self._edited("skill"))
        self.pause_button.on_click(lambda _: self.toggle_pause())
        self.reset_button.on_click(lambda _: self.reset())
        self.scene_button.on_click(lambda _: self._new_scene_clicked())
        self.follow_box.on_update(lambda _: self._follow.clear())  # on again: each page's view as it is now
        self._thread = threading.Thread(target=self._run, daemon=True, name="padl-sim")
        self._update_nodes()

    def _add_blocks(self) -> None:
        """The scene's blocks as nodes, each with an outline shown while it is the target."""
        scene_api, model = self.server.scene, self.sim.model
        for block in self.scene.blocks:
            name = block.label
            node = scene_api.add_frame(f"/blocks/{name}", show_axes=False)
            size = 2 * model.geom_size[model.geom(block_body_name(name)).id]
            scene_api.add_box(f"/blocks/{name}/box", color=_rgb255(BLOCK_COLOURS[block.colour]), dimensions=tuple(size))
            self._highlights[name] = scene_api.add_box(
                f"/blocks/{name}/target", color=HIGHLIGHT_COLOUR, dimensions=tuple(float(v) + 0.12 for v in size),
                wireframe=True, visible=False)
            self._block_nodes.append(node)

    # --- commands (called from viser's threads) ---------------------------------------------------
    def _edited(self, which: str) -> None:
        # viser runs callbacks on a thread pool, one per keystroke: serialise them and read the
        # box's value inside, so the last edit applied is always the latest text
        with self._edit_lock:
            box = self.task_box if which == "task" else self.skill_box
            self.set_commands(**{which: box.value})

    def set_commands(self, task: str | None = None, skill: str | None = None) -> None:
        for text in (task, skill):
            if text is not None and len(text) > MAX_COMMAND_CHARS:
                self._set_status(f"**error:** a command is limited to {MAX_COMMAND_CHARS} characters")
                return
        task = task.strip() if task is not None else None  # "" clears it: the skill command alone
        skill = skill.strip() if skill is not None and skill.strip() else None
        if task is None and skill is None:
            return
        try:
            # parsing and encoding (tens of ms) happen outside the simulation's lock: they fill caches
            plan = None  # None: the task command is unchanged
            if task is not None:
                plan = [s.command for s in self.parser.parse_plan(task)] if task and len(plan_clauses(task)) > 1 else []
                for step in plan or ([task] if task else []):
                    self.parser.parse(step)
            if skill is not None:
                self.controller.skill_latent(skill)
            with self._lock:
                before = self._command_key()
                first = plan[0] if plan else task
                notes = self.controller.set_commands(first, skill)
                taken = plan is not None and self.controller.task_command == first  # not refused as a skill
                if taken:  # a new task command: its plan, or none
                    self.plan, self.plan_step, self._step_ticks = plan, 0, 0
                if taken or self._command_key() != before:
                    self._new_command()
                self.notes = notes
                self._show_commands()
        except PadlError as exc:
            self._set_status(f"**error:** {_md_escape(str(exc))}")

    def _command_key(self):
        return (self.controller.task_command, self.controller.skill_command)

    def _new_command(self) -> None:
        """A command changed: its outcome is still to come."""
        self.outcome, self.outcome_s, self._command_ticks = None, None, 0

    def _show_commands(self) -> None:
        """The status line: the reading (or what was not understood), the plan step, the outcome."""
        notes = "".join(f"<br>not understood: {_md_escape(n)}" for n in self.notes)
        if not self.controller.ready:
            self.target = None
            self._set_status("waiting for a task command or a skill command" + notes)
            return
        task_name, obj, skill_text, _ = self.controller.current()
        self.target = obj
        if obj is None:
            text = f"task: **none** (the skill policy) · skill: *{_md_escape(skill_text)}*"
        else:
            text = f"task: **{task_name}** · object: **{obj}** · skill: *{_md_escape(skill_text)}*"
        if self.plan:
            steps = " → ".join(("**" + _md_escape(s) + "**") if i == self.plan_step else _md_escape(s)
                               for i, s in enumerate(self.plan))
            text = f"plan step {self.plan_step + 1}/{len(self.plan)}: {steps}<br>{text}"
        if self.outcome is not None:
            text += f"<br>**{self.outcome}** after {self.outcome_s:.1f} s"
        self._set_status(text + notes)

    def watch(self, step) -> None:
        """After a control step (under the lock): "done" once the command's task is done, "fell"
        once the character fell (the training rule's test), each shown as it happens."""
        self._command_ticks += 1
        if self.outcome is not None:
            return
        k = None if step.object is None else self.sim.object_names.index(step.object)
        happened = ("fell" if fallen(step.state, self._non_foot)
                    else "done" if command_done(step.task, step.state, k) else None)
        if happened is not None:
            self.outcome, self.outcome_s = happened, self._command_ticks * self.sim.control_dt
            self._show_commands()

    def advance_plan(self, state: SimState) -> None:
        """After a control step (under the lock): the plan's next step once this one succeeded
        or ran DEFAULT_LIMIT_S; the last step stays."""
        if not self.plan or self.plan_step >= len(self.plan) - 1:
            return
        self._step_ticks += 1
        task, obj, _, _ = self.controller.current()
        k = None if obj is None else self.sim.object_names.index(obj)
        if command_done(task, state, k) or self._step_ticks * self.sim.control_dt >= DEFAULT_LIMIT_S:
            self.plan_step, self._step_ticks = self.plan_step + 1, 0
            self.notes = self.controller.set_commands(self.plan[self.plan_step])
            self._new_command()
            self._show_commands()

    def toggle_pause(self) -> None:
        self.paused = not self.paused
        self.pause_button.label = "Resume" if self.paused else "Pause"

    def reset(self) -> None:
        with self._lock:
            stand_at_origin(self.sim, self.scene)
            if self.controller.router is not None:  # back at the start: the blocks passed are ahead again
                self.controller.router.reset()
            self._new_command()
            self._show_commands()
        self._update_nodes()  # drawn even while paused

    def _new_scene_clicked(self) -> None:
        try:
            self.new_scene(self.scene_dropdown.value, int(self.seed_box.value))
        except PadlError as exc:
            self._set_status(f"**error:** {_md_escape(str(exc))}")

    def new_scene(self, choice: str = RING, seed: int = 0) -> None:
        """Swap in a new scene: the ring turned by `seed`, or one of the page's scene files. The
        character starts over in it, the commands cleared (the blocks' names may differ)."""
        if choice != RING and choice not in self.scene_files:
            raise PadlError(f"unknown scene {choice!r}")
        if not 0 <= seed < 2**31:
            raise PadlError("the seed must be in [0, 2^31)")
        scene = ring_scene(ring_angle(seed)) if choice == RING else load_scene(self.scene_files[choice])
        controller = build_controller(self._parts, scene, self._backend, self._routing)  # before the lock: slow
        with self._lock:
            old = self.sim
            for node in self._block_nodes:
                node.remove()
            self._block_nodes, self._highlights = [], {}
            self.controller, self.scene = controller, scene
            self.sim, self.parser = controller.sim, controller.parser
            self._add_blocks()
            self.plan, self.plan_step, self._step_ticks, self.notes = [], 0, 0, []
            self._new_command()
            self._show_commands()
            old.close()
        self._update_nodes()

    def _set_status(self, text: str) -> None:
        self.status = text
        if hasattr(self, "status_md"):
            self.status_md.content = text

    # --- the simulation thread ----------------------------------------------------------------------
    def start(self) -> "WebViewer":
        self._thread.start()
        return self

    def _run(self) -> None:
        dt = self.sim.control_dt
        next_time = time.perf_counter()
        while not self._stop.is_set():
            if not self.paused:
                t0 = time.perf_counter()
                try:
                    with self._lock:
                        if not self.controller.ready:
                            self.sim.step(torch.zeros(1, self.sim.layout.num_dofs))  # hold the default pose
                            state = self.sim.get_state()
                        else:
                            step = self.controller.step()
                            state = step.state
                            self.watch(step)
                            self.advance_plan(state)
                        self.steps += 1
                        self._update_nodes(state)
                except Exception as exc:  # keep serving: show the problem and wait for a reset
                    self.paused = True
                    self._set_status(f"**error:** the simulation stopped ({_md_escape(str(exc))}); press Reset")
                self.busy_s += time.perf_counter() - t0
            next_time += dt
            delay = next_time - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            else:
                next_time = time.perf_counter()  # fell behind: do not try to catch up

    def _update_nodes(self, state: SimState | None = None) -> None:
        """Move the nodes to `state` (default: now), outline the target, and every
        FOLLOW_EVERY steps move each page's camera with the character."""
        if state is None:
            with self._lock:
                state = self.sim.get_state()
                self._draw(state, follow=True)
        else:
            self._draw(state, follow=self.steps % FOLLOW_EVERY == 0)

    def _draw(self, state: SimState, follow: bool) -> None:
        with self.server.atomic():
            for node, pos, quat in zip(self._body_nodes, state.body_pos[0].numpy(), state.body_quat[0].numpy()):
                node.position, node.wxyz = tuple(pos.astype(float)), tuple(quat.astype(float))
            for k, node in enumerate(self._block_nodes):
                node.position = tuple(state.object_pos[0, k].numpy().astype(float))
                node.wxyz = tuple(state.object_quat[0, k].numpy().astype(float))
            for name, outline in self._highlights.items():
                if outline.visible != (name == self.target):
                    outline.visible = name == self.target
        if follow and self.follow_box.value:
            self.follow(tuple(float(v) for v in state.root_pos[0, :2]))

    def follow(self, xy: tuple[float, float]) -> None:
        """Every page's camera looks at the point above `xy` from the same offset: the one the
        page had when following began (the page opened, or "Follow the character" was switched
        back on, so a view framed in the fixed mode is kept)."""
        look = np.array([xy[0], xy[1], LOOK_HEIGHT])
        clients = self.server.get_clients()
        for gone in set(self._follow) - set(clients):
            del self._follow[gone]
        for cid, client in clients.items():
            camera = client.camera
            if cid not in self._follow:
                # read once: the page reports its camera back with a delay, so an offset read
                # while it follows would mix a new look_at with an old position and drift
                self._follow[cid] = np.asarray(camera.position, dtype=float) - np.asarray(camera.look_at, dtype=float)
            with client.atomic():
                camera.look_at = tuple(look)
                camera.position = tuple(look + self._follow[cid])

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.server.stop()
        self.sim.close()


def serve(host: str, port: int, policies_dir: Path | None, parser: str, device: str = "cpu",
          backend: str = "mujoco_cpu", scene: Scene | None = None, routing: bool = True,
          scene_file: Path | None = None) -> None:
    viewer = WebViewer(host, port, policies_dir, parser, device=device, backend=backend, scene=scene,
                       routing=routing, scene_file=scene_file).start()
    print(f"padl serve: http://{host}:{viewer.port} (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:  # the way to stop it: not an error
        pass
    finally:
        viewer.close()
