"""Figure (which bones are drawn, packing into instances), the unit meshes and DebugDraw:
pure numpy, no GL."""
import numpy as np
import pytest

from locomotion.io import bvh
from locomotion.model import Pose, Skeleton
from locomotion.render.character import unit_mesh
from locomotion.render.debug_draw import LIFT, DebugDraw
from locomotion.render.figure import Figure, as_batch, as_colours, pack_bones, palette

# a stick figure standing at the origin facing +Z, left at +X, under a dummy root
STICK = [("Root", -1, (0, 0, 0)), ("Hips", 0, (0, 0.95, 0)), ("Spine", 1, (0, 0.2, 0)),
         ("Chest", 2, (0, 0.25, 0)), ("Neck", 3, (0, 0.15, 0)), ("Head", 4, (0, 0.12, 0)),
         ("LeftArm", 3, (0.18, 0.1, 0)), ("LeftForeArm", 6, (0.0, -0.28, 0)),
         ("LeftHand", 7, (0.0, -0.25, 0)), ("RightArm", 3, (-0.18, 0.1, 0)),
         ("RightForeArm", 9, (0.0, -0.28, 0)), ("RightHand", 10, (0.0, -0.25, 0)),
         ("LeftUpLeg", 1, (0.1, -0.05, 0)), ("LeftLeg", 12, (0, -0.42, 0)),
         ("LeftFoot", 13, (0, -0.42, 0)), ("RightUpLeg", 1, (-0.1, -0.05, 0)),
         ("RightLeg", 15, (0, -0.42, 0)), ("RightFoot", 16, (0, -0.42, 0))]


def stick():
    names, parents, offsets = zip(*STICK)
    return Skeleton(names, np.array(parents), np.array(offsets, float))


def test_stick_figure_bones_skip_the_dummy_root():
    sk = stick()
    fig = Figure.from_skeleton(sk)
    drawn = {tuple(b) for b in fig.bones if b[1] < sk.num_joints}
    expected = {(int(sk.parents[c]), c) for c in range(2, sk.num_joints)}
    assert drawn == expected                      # every body bone, never Root -> Hips
    assert 0 not in fig.spheres and len(fig.spheres) == sk.num_joints - 1
    leaves = {5, 8, 11, 14, 17}
    assert {int(j) for j in fig.tips[:, 0]} == leaves
    head = fig.bone_radius[np.nonzero(fig.bones[:, 0] == 5)[0][0]]
    assert head > 1.5 * fig.bone_radius.min()     # the head is a ball, not a stick
    spine = fig.bone_radius[np.nonzero(fig.bones[:, 1] == 2)[0][0]]
    forearm = fig.bone_radius[np.nonzero(fig.bones[:, 1] == 8)[0][0]]
    assert spine > forearm                        # a torso


def test_bandai_skeleton_hides_joint_root(walk_file):
    clip = bvh.load(walk_file).to_metres_y_up()
    fig = Figure.from_skeleton(clip.skeleton)
    root = clip.skeleton.index("joint_Root")
    assert root not in fig.bones and root not in fig.spheres
    pos = clip.global_positions()[:3]
    caps, _ = pack_bones(fig, pos, palette(3))
    # joint_Root stays at the origin while the body is metres away: no capsule goes there
    ends = caps[:, [0, 1, 2, 4, 5, 6]].reshape(-1, 3)
    assert np.linalg.norm(ends, axis=1).min() > 0.3


def test_pack_bones_puts_capsules_on_the_joints_and_tips_beyond_the_leaves():
    sk = stick()
    fig = Figure.from_skeleton(sk)
    _, p0 = Pose.rest(sk).world(sk)
    pos = np.stack([p0, p0 + (2.0, 0.0, -1.0)])
    colours = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    caps, sph = pack_bones(fig, pos, colours)
    B, S = len(fig.bones), len(fig.spheres)
    assert caps.shape == (2 * B, 12) and sph.shape == (2 * S, 12) and caps.dtype == np.float32
    body = fig.bones[:, 1] < sk.num_joints
    second = caps[B:][body]
    assert np.allclose(second[:, 0:3], pos[1][fig.bones[body, 0]], atol=1e-6)
    assert np.allclose(second[:, 4:7], pos[1][fig.bones[body, 1]], atol=1e-6)
    assert np.all(second[:, 10] >= second[:, 8])   # blue character stays blue
    # the head tip continues Neck -> Head upwards by tip_length
    t = list(fig.tips[:, 0]).index(5)
    tip = fig.points(pos)[0, sk.num_joints + t]
    assert np.allclose(tip, p0[5] + (0, fig.tip_length[t], 0))
    assert np.allclose(sph[:S, 0:3], p0[fig.spheres], atol=1e-6)


def test_end_sites_set_the_tip_lengths():
    names, parents, offsets = zip(*STICK)
    sk = Skeleton(names, np.array(parents), np.array(offsets, float),
                  site_parents=np.array([5, 8]), site_offsets=np.array([[0, 0.16, 0], [0, -0.12, 0]]))
    fig = Figure.from_skeleton(sk)
    tips = dict(zip(fig.tips[:, 0].tolist(), fig.tip_length))
    head_r = fig.bone_radius[list(fig.bones[:, 0]).index(5)]
    assert tips[5] + head_r == pytest.approx(0.16)   # the head's capsule reaches the End Site
    assert tips[8] == pytest.approx(0.12 - fig.bone_radius[list(fig.bones[:, 0]).index(8)])
    assert 0.02 < tips[11] < 0.08                    # no End Site: a short default


def test_left_limbs_are_shaded_lighter():
    fig = Figure.from_skeleton(stick())
    shade = {int(c): s for (p, c), s in zip(fig.bones, fig.bone_shade)}
    assert shade[13] > shade[16] and shade[7] > shade[10]


def test_input_validation():
    with pytest.raises(ValueError, match="expected"):
        as_batch(np.zeros((2, 5, 3)), 18)
    with pytest.raises(ValueError, match="non-finite"):
        as_batch(np.full((18, 3), np.nan), 18)
    assert as_batch(np.zeros((18, 3)), 18).shape == (1, 18, 3)
    with pytest.raises(ValueError, match="colours"):
        as_colours(np.zeros((3, 3)), 2)
    assert as_colours((0.1, 0.2, 0.3), 4).shape == (4, 3)
    assert np.array_equal(as_colours(None, 10)[8], palette(1)[0])   # the palette cycles


def _swept(verts, a, b, ra, rb):
    """The vertex shader's capsule_world for a segment along +Y (basis = identity)."""
    t = verts[:, 3:4]
    return a + (b - a) * t + (ra + (rb - ra) * t) * verts[:, :3]


@pytest.mark.parametrize("capsule", [True, False])
def test_unit_meshes_are_closed_and_wound_outwards(capsule):
    verts, tris = unit_mesh(10, 3, capsule)
    a, b = np.zeros(3), np.array([0.0, 1.0 if capsule else 0.0, 0.0])
    p = _swept(verts, a, b, 0.2, 0.2)
    v0, v1, v2 = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    normal = np.cross(v1 - v0, v2 - v0)
    centre = (v0 + v1 + v2) / 3.0
    axis_point = np.clip(centre[:, 1:2], 0.0, b[1]) * np.array([[0, 1, 0]])
    outward = np.einsum("ij,ij->i", normal, centre - axis_point)
    assert np.all(outward > 0)
    # closed: every edge is shared by exactly two triangles
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), 1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_debug_draw_primitives():
    d = DebugDraw()
    assert d.capsule_instances().shape == (0, 12) and d.sphere_instances().shape == (0, 12)
    d.arrows([[0, 0, 0], [1, 1, 1]], [[0, 0, 2], [0, 0, 0]], (1, 0, 0))   # 2nd: zero length
    shaft, head = d.capsule_instances(), d.cone_instances()
    assert len(shaft) == 1 and len(head) == 1        # the zero-length arrow is skipped
    assert np.allclose(head[0, 4:7], [0, 0, 2]) and head[0, 7] == 0.0   # pointed tip
    assert np.allclose(shaft[0, 0:3], [0, 0, 0]) and np.allclose(shaft[0, 4:7], head[0, 0:3])
    assert head[0, 3] > shaft[0, 3]
    d.clear()
    d.root_trail([[0, 0.9, 0], [0, 0.95, 1], [0, 0.9, 2]])
    trail = d.capsule_instances()
    assert len(trail) == 2 and np.allclose(trail[:, [1, 5]], LIFT)   # flattened onto the floor
    d.clear()
    d.contacts([[0.3, 0.05, 1.0]])
    rings = d.capsule_instances()
    centre = np.array([0.3, LIFT, 1.0])
    assert np.allclose(np.linalg.norm(rings[:, 0:3] - centre, axis=1), 0.09, atol=1e-6)
    assert np.allclose(d.sphere_instances()[0, 0:3], [0.3, 0.05, 1.0])


def test_heading_and_velocity_arrows_follow_the_conventions():
    d = DebugDraw()
    d.heading([[1.0, 0.9, 2.0]], [np.pi / 2], length=0.5)   # yaw 90 deg faces +X
    tip = d.cone_instances()[-1, 4:7]
    assert np.allclose(tip, [1.5, 2 * LIFT, 2.0], atol=1e-6)
    d.clear()
    d.velocity([[0.0, 0.9, 0.0]], [[0.0, 0.5, 2.0]], seconds=0.5)
    tip = d.cone_instances()[-1, 4:7]
    assert np.allclose(tip, [0.0, 0.3, 1.0], atol=1e-6)   # ground velocity only
