"""Scenes from files: what they build, and the one-line refusals of bad ones."""

import math
import subprocess
import sys

import pytest
import torch
import yaml

from padl.control.scene_file import footprints_overlap, load_scene, parse_scene, ring_scene
from padl.errors import PadlError
from padl.sim import SceneConfig, SimConfig, make_simulator
from padl.sim.scene import BlockConfig

GOOD = {"blocks": [{"name": "red", "pos": [4.0, 0.0]},
                   {"name": "teal", "colour": "blue", "pos": [2.0, 0.5], "size": [0.5, 0.3, 0.8], "yaw_deg": 30}],
        "character": {"pos": [0.5, -0.5], "heading_deg": 90}}


def test_a_scene_file_builds_its_blocks_where_it_says(tmp_path):
    path = tmp_path / "scene.yaml"
    path.write_text(yaml.safe_dump(GOOD))
    scene = load_scene(path)
    assert scene.names == ["red", "teal"] and scene.start_xy == (0.5, -0.5) and scene.heading_deg == 90.0
    with make_simulator(SimConfig(num_envs=1), SceneConfig(blocks=scene.blocks)) as sim:
        assert sim.object_names == ("red", "teal")
        state = sim.get_state()
        assert torch.allclose(state.object_pos[0, 1], torch.tensor([2.0, 0.5, 0.4], dtype=state.object_pos.dtype), atol=1e-6)
        q = state.object_quat[0, 1]
        assert math.degrees(2 * math.atan2(float(q[3]), float(q[0]))) == pytest.approx(30.0, abs=1e-4)
        g = sim.model.geom("block_teal")
        assert tuple(2 * g.size) == pytest.approx((0.5, 0.3, 0.8))
    assert ring_scene().names == ["red", "green", "blue", "orange", "purple"]  # the default stays the ring


@pytest.mark.parametrize("change, words", [
    ({"blocks": [{"name": "red", "pos": [2, 0]}, {"name": "blue", "pos": [2.3, 0.1]}]}, "overlap"),
    ({"blocks": [{"name": "red", "colour": "mauve", "pos": [2, 0]}]}, "unknown colour 'mauve'"),
    ({"blocks": [{"name": "crate", "colour": "red", "pos": [2, 0]}]}, "not a colour word"),
    ({"blocks": [{"name": "red", "pos": [2, 0], "size": [0.4, 0.4, 40]}]}, "each side must be"),
    ({"blocks": [{"name": "red", "pos": [2, 0], "size": [0.0, 0.4, 1]}]}, "each side must be"),
    ({"blocks": [{"name": "red", "pos": [200, 0]}]}, "from the origin"),
    ({"blocks": [{"name": "red", "pos": [0.3, 0]}]}, "character's start"),
    ({"blocks": [{"name": "red", "pos": [2, 0]}, {"name": "red", "pos": [4, 0]}]}, "two blocks are named"),
    ({"blocks": [{"name": "red", "pos": [2]}]}, "pos must be a list of 2"),
    ({"blocks": [{"name": "red", "pos": [2, "x"]}]}, "pos must be a list of 2"),
    ({"blocks": [{"name": "red"}]}, "pos required"),
    ({"blocks": []}, "1 to 12 blocks"),
    ({"blocks": [{"name": "red", "pos": [2, 0]}], "camera": 1}, "a scene is a mapping"),
    ({"blocks": [{"name": "red", "pos": [2, 0]}], "character": {"pos": [0, 0], "speed": 2}}, "character is a mapping"),
])
def test_a_bad_scene_is_refused_in_one_line(change, words):
    with pytest.raises(PadlError, match=words) as err:
        parse_scene(change, "s.yaml")
    assert "\n" not in str(err.value)


def test_footprints_overlap_by_their_turned_rectangles():
    a = BlockConfig("red", (0.0, 0.0), (2.0, 0.2, 1.0))
    assert footprints_overlap(a, BlockConfig("blue", (0.0, 0.5), (2.0, 0.2, 1.0), yaw_deg=90))  # a cross
    assert not footprints_overlap(a, BlockConfig("blue", (0.0, 0.5), (2.0, 0.2, 1.0)))  # side by side
    assert not footprints_overlap(a, BlockConfig("blue", (1.3, 0.4), (0.4, 0.4, 1.0), yaw_deg=45))


def test_play_refuses_a_bad_scene_file_before_loading_anything(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("blocks:\n  - {name: red, pos: [2, 0]}\n  - {name: blue, pos: [2.1, 0]}\n")
    proc = subprocess.run([sys.executable, "-m", "padl", "play", "--scene", str(bad), "--task-command",
                           "go to the red block", "--json"], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("padl: error: ") and "overlap" in lines[0]


def test_play_on_a_scene_takes_its_objects_from_the_file(tmp_path, policies_dir):
    from padl.control.play import play

    scene = parse_scene({"blocks": [{"name": "red", "pos": [3.0, 0.0]}, {"name": "teal", "colour": "blue",
                                     "pos": [0.0, 3.0]}], "character": {"pos": [0, 0], "heading_deg": 90}})
    out = play(None, 0.5, task_command="walk to the teal block", policies_dir=policies_dir, scene=scene,
               progress=False)
    assert out["commands"][0]["object"] == "teal"
    # a colour the scene lacks goes to the scene's block nearest in hue, never to a ring block
    other = play(None, 0.5, task_command="walk to the purple block", policies_dir=policies_dir, scene=scene,
                 progress=False)
    assert other["commands"][0]["object"] in ("red", "teal")


def test_a_seed_moves_and_turns_the_scene_start_within_its_bounds():
    from padl.control.scene_file import START_JITTER_DEG, START_JITTER_M, seeded_scene

    scene = parse_scene(GOOD)
    assert seeded_scene(scene, 0) is scene  # seed 0: the file as written
    starts = {}
    for seed in range(1, 11):
        moved = seeded_scene(scene, seed)
        assert moved.blocks == scene.blocks
        dx, dy = moved.start_xy[0] - 0.5, moved.start_xy[1] + 0.5
        turn = moved.heading_deg - 90
        assert max(abs(dx), abs(dy)) <= START_JITTER_M and abs(turn) <= START_JITTER_DEG
        assert seeded_scene(scene, seed) == moved  # the same seed, the same start
        starts[seed] = (round(dx, 6), round(dy, 6), round(turn, 6))
    assert len(set(starts.values())) == 10
    # the draws spread over the bounds rather than sitting near the middle
    assert max(abs(s[2]) for s in starts.values()) > START_JITTER_DEG / 2


def test_the_shipped_scenes_load_and_the_mirrored_demo_is_the_demo_reflected():
    from padl.control.scene_file import shipped_scenes

    scenes = {name: load_scene(path) for name, path in shipped_scenes().items()}
    assert {"halfway", "halfway_far", "crossing", "demo", "demo_mirrored"} <= set(scenes)
    demo, mirrored = scenes["demo"], scenes["demo_mirrored"]
    reflected = {b.label: (b.position[0], -b.position[1]) for b in demo.blocks}
    assert {b.label: tuple(b.position) for b in mirrored.blocks} == reflected
    assert mirrored.start_xy == (demo.start_xy[0], -demo.start_xy[1]) and mirrored.heading_deg == -demo.heading_deg
