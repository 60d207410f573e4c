"""Forward kinematics against an independent 4x4 matrix chain written here: its own BVH
tokenizer and Euler matrices, nothing from the package, on every file in ../shared/mocap."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, mocap_files, needs_mocap
from locomotion import cli, quat
from locomotion.io import bvh
from locomotion.kernels.fk import end_sites_into, fk_into, fk_range_into
from locomotion.model import Pose, Skeleton

FRAME_STEP = 10  # every 10th frame of every file keeps this fast


# ---------------------------------------------------------------- independent reference
def parse_bvh(path):
    """Minimal BVH reader: joints (name, parent, offset, channels), end sites, motion."""
    text = open(path, encoding="utf-8-sig").read()
    head, motion = text.split("MOTION")
    toks = head.split()
    joints, sites, stack, i = [], [], [], 0
    while i < len(toks):
        t = toks[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": toks[i + 1], "parent": stack[-1] if stack else -1})
            stack.append(len(joints) - 1)
            i += 2
        elif t == "End":
            sites.append({"parent": stack[-1]})
            stack.append("site")
            i += 2
        elif t == "OFFSET":
            target = sites[-1] if stack[-1] == "site" else joints[stack[-1]]
            target["offset"] = np.array([float(x) for x in toks[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(toks[i + 1])
            joints[stack[-1]]["channels"] = toks[i + 2:i + 2 + n]
            i += 2 + n
        elif t == "}":
            stack.pop()
            i += 1
        else:
            i += 1
    lines = [ln for ln in motion.splitlines() if ln.strip()]
    frames = int(lines[0].split(":")[1])
    frame_time = float(lines[1].split(":")[1])
    data = np.array([[float(x) for x in ln.split()] for ln in lines[2:2 + frames]])
    return joints, sites, frame_time, data


def axis_matrices(axis, deg):
    """(F, 4, 4) homogeneous rotations about X/Y/Z by angles in degrees."""
    r = np.radians(deg)
    c, s = np.cos(r), np.sin(r)
    m = np.zeros((len(r), 4, 4))
    m[:, 3, 3] = 1
    a, b = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - a - b
    m[:, k, k] = 1
    m[:, a, a], m[:, a, b], m[:, b, a], m[:, b, b] = c, -s, s, c
    return m


def reference_positions(joints, sites, data):
    """(F, J + E, 3) world positions: G_j = G_parent @ T(offset or position channels) @ R..."""
    F = data.shape[0]
    world, col = [], 0
    for jt in joints:
        local = np.tile(np.eye(4), (F, 1, 1))
        local[:, :3, 3] = jt["offset"]
        rot = np.tile(np.eye(4), (F, 1, 1))
        for ch in jt.get("channels", []):
            if ch.endswith("position"):  # position channels replace the offset
                local[:, "XYZ".index(ch[0]), 3] = data[:, col]
            else:
                rot = rot @ axis_matrices(ch[0], data[:, col])
            col += 1
        local = local @ rot
        world.append(local if jt["parent"] < 0 else world[jt["parent"]] @ local)
    pos = [w[:, :3, 3] for w in world]
    for st in sites:
        pos.append((world[st["parent"]] @ np.append(st["offset"], 1.0))[:, :3])
    return np.stack(pos, axis=1)


def body_height(joints, sites, pos0):
    """Up (Y) extent of frame 0 over the body: joints from the first one with two children
    down (dummy roots above the hips sit at the origin, not on the body), and their sites."""
    kids = [sum(1 for j in joints if j["parent"] == i) for i in range(len(joints))]
    b = next((i for i, k in enumerate(kids) if k >= 2), 0)
    keep = [i >= b for i in range(len(joints))] + [s["parent"] >= b for s in sites]
    y = pos0[np.array(keep), 1]
    return y.max() - y.min()


# ---------------------------------------------------------------- mocap, every file
@needs_mocap
@pytest.mark.parametrize("path", mocap_files(), ids=lambda p: p.name)
def test_cli_inspect_and_fk_match_independent_chain(path, tmp_path, capsys):
    joints, sites, frame_time, data = parse_bvh(path)
    sub = data[::FRAME_STEP]
    want = reference_positions(joints, sites, sub)
    height = body_height(joints, sites, want[0])
    assert height > 100  # a person in centimetres

    assert cli.main(["inspect", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == data.shape[0]
    assert info["joints"] == len(joints)
    assert info["end_sites"] == len(sites)
    assert info["frame_time"] == frame_time
    assert info["names"] == [j["name"] for j in joints]
    assert info["parents"] == [j["parent"] for j in joints]
    assert info["duration"] == pytest.approx((data.shape[0] - 1) * frame_time, rel=1e-12)
    assert info["height"] == pytest.approx(height, rel=1e-9)
    assert (info["units"], info["up_axis"]) == ("cm", "Y")

    out = tmp_path / "p.npy"
    assert cli.main(["fk", str(path), "--out", str(out), "--end-sites"]) == 0
    got = np.load(out)
    assert got.dtype == np.float64 and got.shape == (data.shape[0], len(joints) + len(sites), 3)
    assert np.abs(got[::FRAME_STEP] - want).max() < 1e-4 * height
    assert cli.main(["fk", str(path), "--out", str(out)]) == 0
    joints_only = np.load(out)
    assert joints_only.shape == (data.shape[0], len(joints), 3)
    assert np.array_equal(joints_only, got[:, :len(joints)])


# ---------------------------------------------------------------- kernels on small skeletons
def random_chain(rng, N, J):
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, J)], dtype=np.int32)
    rot = quat.normalize(rng.normal(size=(N, J, 4)))
    pos = rng.normal(size=(N, J, 3))
    return parents, np.ascontiguousarray(rot), pos


def reference_from_quats(parents, rot, pos):
    """Matrix chain from the kernels' inputs (matrices via quat.to_matrix, checked in test_quat)."""
    m = quat.to_matrix(rot)
    gm, gp = np.empty_like(m), np.empty_like(pos)
    for j, p in enumerate(parents):
        gm[:, j] = m[:, j] if p < 0 else gm[:, p] @ m[:, j]
        gp[:, j] = pos[:, j] if p < 0 else gp[:, p] + np.einsum("nij,nj->ni", gm[:, p], pos[:, j])
    return gm, gp


def test_fk_into_random_trees_and_float32():
    rng = np.random.default_rng(1)
    parents, rot, pos = random_chain(rng, 50, 17)
    gm, gp = reference_from_quats(parents, rot, pos)
    out_rot, out_pos = np.empty_like(rot), np.empty_like(pos)
    fk_into(out_rot, out_pos, rot, pos, parents)
    assert np.abs(quat.to_matrix(out_rot) - gm).max() < 1e-12
    assert np.abs(out_pos - gp).max() < 1e-12
    r32, p32 = rot.astype(np.float32), pos.astype(np.float32)
    o32r, o32p = np.empty_like(r32), np.empty_like(p32)
    fk_into(o32r, o32p, r32, p32, parents)
    assert o32p.dtype == np.float32 and np.abs(o32p - gp).max() < 1e-4


def test_fk_range_into_recomputes_a_subtree_only():
    rng = np.random.default_rng(2)
    parents, rot, pos = random_chain(rng, 8, 12)
    full_r, full_p = np.empty_like(rot), np.empty_like(pos)
    fk_into(full_r, full_p, rot, pos, parents)
    rot2 = rot.copy()
    rot2[:, 7:] = quat.normalize(rng.normal(size=(8, 5, 4)))  # "IK" changed joints 7..11
    want_r, want_p = np.empty_like(rot), np.empty_like(pos)
    fk_into(want_r, want_p, rot2, pos, parents)
    out_r, out_p = full_r.copy(), full_p.copy()
    fk_range_into(out_r, out_p, rot2, pos, parents, 7, 12)
    assert np.array_equal(out_r, want_r) and np.array_equal(out_p, want_p)
    assert np.array_equal(out_r[:, :7], full_r[:, :7])


def test_end_sites_and_pose_world_single_pose_path():
    rng = np.random.default_rng(3)
    parents, rot, pos = random_chain(rng, 1, 9)
    gm, gp = reference_from_quats(parents, rot, pos)
    site_parents = np.array([8, 3, 8], dtype=np.int32)
    site_offsets = rng.normal(size=(3, 3))
    w_rot, w_pos = np.empty_like(rot), np.empty_like(pos)
    fk_into(w_rot, w_pos, rot, pos, parents)
    sites = np.empty((1, 3, 3))
    end_sites_into(sites, w_rot, w_pos, site_parents, site_offsets)
    for e, p in enumerate(site_parents):
        assert np.abs(sites[0, e] - (gp[0, p] + gm[0, p] @ site_offsets[e])).max() < 1e-12

    sk = Skeleton(tuple(f"j{j}" for j in range(9)), parents, pos[0])
    r, p = Pose(rot[0], pos[0]).world(sk)
    assert np.abs(p - gp[0]).max() < 1e-12 and np.abs(quat.to_matrix(r) - gm[0]).max() < 1e-12


def test_zero_length_bone_and_identity_rotations():
    parents = np.array([-1, 0, 1], dtype=np.int32)
    rot = np.zeros((1, 3, 4))
    rot[..., 0] = 1
    pos = np.array([[[1.0, 2, 3], [0, 0, 0], [0, 1, 0]]])
    out_r, out_p = np.empty_like(rot), np.empty_like(pos)
    fk_into(out_r, out_p, rot, pos, parents)
    assert np.array_equal(out_p[0], [[1, 2, 3], [1, 2, 3], [1, 3, 3]])
    assert np.array_equal(out_r, rot)


@needs_mocap
def test_clip_global_positions_are_deterministic(walk_file):
    clip = bvh.load(walk_file)
    assert np.array_equal(clip.global_positions(True), clip.global_positions(True))


# ---------------------------------------------------------------- benchmark plumbing
def test_bench_numpy_baseline_computes_the_same_fk():
    from locomotion.bench.numpy_pipeline import fk_numpy
    rng = np.random.default_rng(4)
    parents, rot, pos = random_chain(rng, 30, 14)
    want_r, want_p = np.empty_like(rot), np.empty_like(pos)
    fk_into(want_r, want_p, rot, pos, parents)
    got_r, got_p = fk_numpy(rot, pos, parents)
    assert np.abs(got_r - want_r).max() < 1e-12 and np.abs(got_p - want_p).max() < 1e-12


def test_bench_fk_json_keys():
    r = subprocess.run([sys.executable, "-m", "locomotion.bench", "fk", "--json", "--quick"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    obj = json.loads(r.stdout)
    assert set(obj) == {"joints", "single_pose_us", "batch_joint_transforms_per_s",
                        "numpy_joint_transforms_per_s"}
    assert set(obj["single_pose_us"]) == {"median", "p99"}
    assert set(obj["batch_joint_transforms_per_s"]) == {"1", "1000", "100000"}
    assert set(obj["numpy_joint_transforms_per_s"]) == {"1000", "100000"}
    values = [obj["single_pose_us"]["median"], obj["single_pose_us"]["p99"],
              *obj["batch_joint_transforms_per_s"].values(), *obj["numpy_joint_transforms_per_s"].values()]
    assert all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in values)
    assert obj["single_pose_us"]["p99"] >= obj["single_pose_us"]["median"]
