import os
from pathlib import Path

import numpy as np
import pytest
import torch

from padl.character.kinematics import forward_kinematics, kinematic_tree
from padl.character.layout import default_layout, load_character_model
from padl.character.rotations import matrix_to_quat, quat_normalize, xyz_hinges_to_quat
from padl.errors import PadlError
from padl.motion.dataset import load_dataset
from padl.motion.importers import import_motions
from padl.motion.importers.ase import import_ase, restricted_load_npy
from padl.motion.importers.common import lowest_foot_points, three_hinges_within_limits
from padl.motion.importers.deepmimic import import_deepmimic
from tests.motion.helpers import smooth_motion, write_ase, write_deepmimic

TREE = kinematic_tree(load_character_model())


def _fk(qpos):
    pos, rot = forward_kinematics(torch.as_tensor(qpos, dtype=torch.float64), TREE)
    return pos, matrix_to_quat(rot)


def _same_rotations(a, b, atol):
    return torch.minimum((a - b).abs().amax(-1), (a + b).abs().amax(-1)).max() < atol


def test_decomposition_is_exact_on_random_rotations(rng):
    q = quat_normalize(torch.as_tensor(rng.normal(size=(2000, 4))))
    wide = torch.tensor([-4.0, -4.0, -4.0], dtype=torch.float64)
    angles = three_hinges_within_limits(q, wide, -wide)
    assert _same_rotations(xyz_hinges_to_quat(angles), q, 1e-9)


def test_decomposition_prefers_the_solution_inside_the_limits():
    layout = default_layout()
    hip = layout.hinge_names.index("right_hip_x")
    low = torch.as_tensor(layout.dof_low[hip : hip + 3])
    high = torch.as_tensor(layout.dof_high[hip : hip + 3])
    deep_flexion = torch.tensor([[0.2, -2.2, 0.1]], dtype=torch.float64)  # |y| > pi/2
    got = three_hinges_within_limits(xyz_hinges_to_quat(deep_flexion), low, high)
    assert torch.allclose(got, deep_flexion, atol=1e-9)


def test_deepmimic_round_trip(tmp_path, rng):
    qpos = smooth_motion(rng, frames=30)
    right_hand = default_layout().hinge_names.index("right_hand_x")
    qpos[:, 7 + right_hand : 10 + right_hand] = 0.0  # DeepMimic has no wrist
    path = tmp_path / "humanoid3d_test_walk.txt"
    write_deepmimic(path, qpos)
    clip_id, clip, loop = import_deepmimic(path)
    assert clip_id == "test_walk" and loop and clip.fps == 30.0
    got = clip.qpos.astype(np.float64)
    shift = got[0, 2] - qpos[0, 2]
    assert np.allclose(got[:, 2] - qpos[:, 2], shift, atol=1e-5)  # one vertical shift for the clip
    assert np.allclose(got[:, :2], qpos[:, :2], atol=1e-5)
    pos_a, quat_a = _fk(qpos)
    pos_b, quat_b = _fk(np.concatenate((got[:, :2], got[:, 2:3] - shift, got[:, 3:]), 1))
    assert (pos_a - pos_b).abs().max() < 1e-4
    assert _same_rotations(quat_a, quat_b, 1e-4)  # every body orientation reproduced
    assert np.all(got[:, 7 + right_hand : 10 + right_hand] == 0)


def test_import_grounds_the_feet(tmp_path, rng):
    qpos = smooth_motion(rng, frames=20)
    qpos[:, 2] += 0.5  # floating
    write_deepmimic(tmp_path / "float.txt", qpos)
    _, clip, _ = import_deepmimic(tmp_path / "float.txt")
    low = lowest_foot_points(torch.as_tensor(clip.qpos))
    assert abs(low.min().item()) < 1e-5


def test_ase_import_fk_within_a_centimetre(tmp_path, rng):
    qpos = smooth_motion(rng, frames=25)
    path = tmp_path / "RL_Avatar_Atk_2xCombo01_Motion.npy"
    write_ase(path, qpos, fps=30.0)
    clip_id, clip, _ = import_ase(path)
    assert clip_id == "Atk_2xCombo01" and clip.fps == 30.0
    got = clip.qpos.astype(np.float64)
    shift = got[0, 2] - qpos[0, 2]
    pos_src, _ = _fk(qpos)
    pos_imp, _ = _fk(got)
    err = (pos_imp - pos_src - torch.tensor([0.0, 0.0, shift], dtype=torch.float64)).norm(dim=-1)
    assert err.max() < 0.01


def test_restricted_unpickler_refuses_code(tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    path = tmp_path / "evil.npy"
    np.save(path, np.array(Evil(), dtype=object), allow_pickle=True)
    with pytest.raises(PadlError, match="refused to load"):
        restricted_load_npy(path)
    with pytest.raises(PadlError, match="refused"):
        import_ase(path)
    assert not marker.exists()


@pytest.mark.parametrize(
    "override, message",
    [
        ({"is_local": False}, "is_local"),
        ({"fps": -1}, "fps"),
        ({"skeleton_tree": {"node_names": ["pelvis"]}}, "node_names"),
    ],
)
def test_ase_validation(tmp_path, rng, override, message):
    path = tmp_path / "bad.npy"
    write_ase(path, smooth_motion(rng, frames=5), **override)
    with pytest.raises(PadlError, match=message):
        import_ase(path)


def test_deepmimic_validation(tmp_path):
    cases = {
        "nojson.txt": ("not json", "not a DeepMimic"),
        "noframes.txt": ('{"Loop": "wrap"}', "Frames"),
        "short.txt": ('{"Frames": [[0.1, 1, 2]]}', "44 numbers"),
        "one.txt": ('{"Frames": [' + ",".join(["[0.1" + ", 1" * 43 + "]"]) + "]}", "at least 2"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(PadlError, match=message):
            import_deepmimic(tmp_path / name)


def test_import_is_all_or_nothing(tmp_path, rng):
    good = tmp_path / "humanoid3d_good.txt"
    write_deepmimic(good, smooth_motion(rng, frames=10))
    bad = tmp_path / "humanoid3d_bad.txt"
    bad.write_text('{"Frames": []}')
    out = tmp_path / "out"
    with pytest.raises(PadlError):
        import_motions([good, bad], "deepmimic", out)
    assert not out.exists() or not any(out.iterdir())
    captions = tmp_path / "captions.yaml"
    captions.write_text("good: [walk forward, a walk]\n")
    ds = import_motions([good], "deepmimic", out, captions)
    assert [c.id for c in ds.clips] == ["good"] and ds.clips[0].captions == ["walk forward", "a walk"]
    # merging a second import keeps the first clip
    other = tmp_path / "humanoid3d_other.txt"
    write_deepmimic(other, smooth_motion(rng, frames=10))
    ds = import_motions([other], "deepmimic", out)
    assert sorted(c.id for c in load_dataset(out, check_clips=True).clips) == ["good", "other"]
    captions.write_text("missing: [x]\nother: [stroll]\n")  # a captions file may name more clips than one import brings
    ds = import_motions([other], "deepmimic", out, captions)
    assert [c.id for c in ds.clips] == ["good", "other"] and ds.clips[1].captions == ["stroll"]


# the 87 files of ASE's sword-and-shield set (ase/data/motions/reallusion_sword_shield), by name only
ASE_SWORD_SHIELD = (
    [f"Atk_2xCombo0{i}" for i in range(1, 6)] + [f"Atk_3xCombo0{i}" for i in range(1, 8)]
    + [f"Atk_4xCombo0{i}" for i in range(1, 4)]
    + ["Atk_Jump", "Atk_Kick", "Atk_ShieldCharge", "Atk_ShieldSwipe01", "Atk_ShieldSwipe02", "Atk_SlashDown",
       "Atk_SlashLeft", "Atk_SlashRight", "Atk_SlashUp", "Atk_Spin", "Atk_Stab"]
    + [f"Counter_Atk0{i}" for i in range(1, 6)] + ["Dodge_Backward", "Dodgle_Left", "Dodgle_Right"]
    + [f"Fall_{s}" for s in ("Backward", "Left", "Right", "SpinLeft", "SpinRight")]
    + [f"Idle_{s}{z}" for s in ("Alert", "Battle", "Ready") for z in ("(0)", "")]
    + ["Kill_2xCombo01", "Kill_2xCombo02", "Kill_3xCombo01", "Kill_3xCombo02", "Kill_4xCombo01"]
    + [f"Run{s}" for s in ("Backward", "Forward", "Left", "Right")]
    + [f"Shield_Block{s}" for s in ("Backward", "Crouch", "Down", "Left", "Right", "Up")]
    + [f"Standoff_{s}" for s in ("Circle", "Feint", "Swing")]
    + [f"Sword_ParryBackward0{i}" for i in range(1, 5)]
    + [f"Sword_Parry{s}" for s in ("Crouch", "Down", "Left", "Right", "Up")]
    + [f"Taunt_{s}" for s in ("PoundChest", "Roar", "ShieldKnock")]
    + ["TurnLeft180", "TurnLeft90", "TurnRight180", "TurnRight90"]
    + [f"Walk{s}0{i}" for s in ("Backward", "Forward", "Left", "Right") for i in (1, 2)]
)


def test_the_shipped_ase_captions_caption_every_file_of_the_set():
    from importlib import resources

    from padl.motion.importers import load_captions
    from padl.motion.importers.ase import clip_id_from_path

    captions = load_captions(Path(str(resources.files("padl.data") / "ase_sword_shield.yaml")))
    ids = [clip_id_from_path(Path(f"RL_Avatar_{name}_Motion.npy")) for name in ASE_SWORD_SHIELD]
    assert len(ids) == len(set(ids)) == 87
    assert sorted(captions) == sorted(ids) and all(1 <= len(c) <= 3 for c in captions.values())
    assert clip_id_from_path(Path("RL_Avatar_Idle_Alert(0)_Motion.npy")) == "Idle_Alert_0"


def test_an_ase_import_of_part_of_the_set_takes_the_shipped_captions(tmp_path, rng):
    from importlib import resources

    sources = []
    for name in ("Atk_Kick", "Idle_Battle(0)", "Shield_BlockCrouch"):
        sources.append(tmp_path / f"RL_Avatar_{name}_Motion.npy")
        write_ase(sources[-1], smooth_motion(rng, frames=8), fps=30.0)
    shipped = Path(str(resources.files("padl.data") / "ase_sword_shield.yaml"))
    ds = import_motions(sources, "ase", tmp_path / "out", shipped)
    assert [c.id for c in ds.clips] == ["Atk_Kick", "Idle_Battle_0", "Shield_BlockCrouch"]
    assert ds.clips[2].captions[0] == "raise the shield and crouch"
    assert load_dataset(tmp_path / "out", check_clips=True).clips[1].captions[0] == "stand in a fighting stance"
