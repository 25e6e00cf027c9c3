"""`padl serve`: the simulated character and blocks live in the browser (viser), driven by
two text boxes (task command, skill command) that take effect at the next control step.

One thread simulates and drives the character at real time (30 Hz control) and
moves the scene's nodes; viser's callbacks (its own threads) only change the
controller's commands, under a lock.
"""

from __future__ import annotations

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
from padl.control.play import DEFAULT_LIMIT_S, command_done, make_controller, stand_at_origin
from padl.control.scene_file import Scene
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


class WebViewer:
    """The live viewer: `start()` begins the simulation thread, `close()` ends everything."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, policies_dir: Path | None = None,
                 parser: str = "minilm", embedding: Path | None = None, device: str = "cpu",
                 backend: str = "mujoco_cpu", scene: Scene | None = None, routing: bool = True):
        import viser

        self.controller = make_controller(policies_dir, parser, embedding, device=device, backend=backend, scene=scene,
                                          routing=routing)
        self.scene = self.controller.scene
        self.sim, self.parser = self.controller.sim, self.controller.parser
        self._lock = threading.Lock()  # the simulation and the controller's commands
        self._edit_lock = threading.Lock()  # one text-box edit at a time, each applying the box's latest value
        self._stop = threading.Event()
        self.paused = False
        self.steps = 0
        self.busy_s = 0.0  # time spent simulating, driving and updating the scene (for benchmarks)
        self.status = "Type a task command (e.g. *knock over the blue block*) and a skill command."
        # a compound task command's steps (their task commands), the step now and its control steps so far
        self.plan: list[str] = []
        self.plan_step = 0
        self._step_ticks = 0

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = self.server.get_port()
        camera = getattr(self.server, "initial_camera", None)
        if camera is not None:  # look at the character from the front-left, as padl render does
            camera.position, camera.look_at = (4.0, -4.0, 2.5), (0.0, 0.0, 0.8)
        scene = self.server.scene
        scene.add_grid("/floor", width=20.0, height=20.0, cell_size=1.0)
        model = self.sim.model
        self._body_nodes = []
        for b, body in enumerate(BODY_NAMES):
            self._body_nodes.append(scene.add_frame(f"/character/{body}", show_axes=False))
            for g in np.flatnonzero(model.geom_bodyid == b + 1):
                _add_geom(scene, f"/character/{body}/g{g}", model, int(g))
        self._block_nodes = []
        for block in self.scene.blocks:
            name = block.label
            node = scene.add_frame(f"/blocks/{name}", show_axes=False)
            g = model.geom(block_body_name(name)).id
            scene.add_box(f"/blocks/{name}/box", color=_rgb255(BLOCK_COLOURS[block.colour]),
                          dimensions=tuple(2 * model.geom_size[g]))
            self._block_nodes.append(node)

        gui = self.server.gui
        self.task_box = gui.add_text("Task command", "", hint=f"at most {MAX_COMMAND_CHARS} characters")
        self.skill_box = gui.add_text("Skill command", "", hint="e.g. shield charge forward")
        self.status_md = gui.add_markdown(self.status)
        self.pause_button = gui.add_button("Pause")
        self.reset_button = gui.add_button("Reset")
        self.task_box.on_update(lambda _: self._edited("task"))
        self.skill_box.on_update(lambda _: self._edited("skill"))
        self.pause_button.on_click(lambda _: self.toggle_pause())
        self.reset_button.on_click(lambda _: self.reset())
        self._thread = threading.Thread(target=self._run, daemon=True, name="padl-sim")
        self._update_nodes()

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
                self.controller.set_commands(plan[0] if plan else task, skill)
                if plan is not None:  # a new task command: its plan, or none
                    self.plan, self.plan_step, self._step_ticks = plan, 0, 0
                self._show_commands()
        except PadlError as exc:
            self._set_status(f"**error:** {_md_escape(str(exc))}")

    def _show_commands(self) -> None:
        if not self.controller.ready:
            self._set_status("waiting for a task command or a skill command")
            return
        task_name, obj, skill_text, _ = self.controller.current()
        if obj is None:
            text = f"task: **none** (the skill policy) · skill: *{_md_escape(skill_text)}*"
        else:
            text = f"task: **{task_name}** · object: **{obj}** · skill: *{_md_escape(skill_text)}*"
        if self.plan:
            steps = " → ".join(("**" + _md_escape(s) + "**") if i == self.plan_step else _md_escape(s)
                               for i, s in enumerate(self.plan))
            text = f"plan step {self.plan_step + 1}/{len(self.plan)}: {steps}<br>{text}"
        self._set_status(text)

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
            self.controller.set_commands(self.plan[self.plan_step])
            self._show_commands()

    def toggle_pause(self) -> None:
        self.paused = not self.paused
        self.pause_button.label = "Resume" if self.paused else "Pause"

    def reset(self) -> None:
        with self._lock:
            stand_at_origin(self.sim, self.scene)
            if self.controller.router is not None:  # back at the start: the blocks passed are ahead again
                self.controller.router.reset()
        self._update_nodes()  # drawn even while paused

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
                            state = self.controller.step().state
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
        if state is None:
            with self._lock:
                state = self.sim.get_state()
        with self.server.atomic():
            for node, pos, quat in zip(self._body_nodes, state.body_pos[0].numpy(), state.body_quat[0].numpy()):
                node.position, node.wxyz = tuple(pos.astype(float)), tuple(quat.astype(float))
            for k, node in enumerate(self._block_nodes):
                node.position = tuple(state.object_pos[0, k].numpy().astype(float))
                node.wxyz = tuple(state.object_quat[0, k].numpy().astype(float))

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.server.stop()
        self.sim.close()


def serve(host: str, port: int, policies_dir: Path | None, parser: str, device: str = "cpu",
          backend: str = "mujoco_cpu", scene: Scene | None = None, routing: bool = True) -> None:
    viewer = WebViewer(host, port, policies_dir, parser, device=device, backend=backend, scene=scene,
                       routing=routing).start()
    print(f"padl serve: http://{host}:{viewer.port} (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:  # the way to stop it: not an error
        pass
    finally:
        viewer.close()
