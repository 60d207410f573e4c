"""Forward kinematics: local rotations/translations -> world (model) rotations/positions."""
from numba import njit, prange

from .chunks import all_rows, chunk_rows, num_chunks
from .quat import q_mul, q_rotate

# Fused multiply-add only (no reassociation, no NaN assumptions): ~1.2-1.3x the throughput,
# results stay deterministic and within rounding of the unfused formulas.
FMA = {"contract"}


@njit(cache=True, inline="always")
def fk_joint(out_rot, out_pos, rot_ls, pos_ls, parents, n, j):
    """World transform of joint j of pose n, from its parent's (already in out_*)."""
    # Every input of the joint is read into locals before anything is stored: out_* might
    # alias the inputs as far as LLVM knows, so a load issued after a store cannot be hoisted
    # and the loop ran ~4x slower (25 vs 105 M joints/s at N=100,000, float64, this machine).
    lw, lx, ly, lz = rot_ls[n, j, 0], rot_ls[n, j, 1], rot_ls[n, j, 2], rot_ls[n, j, 3]
    tx, ty, tz = pos_ls[n, j, 0], pos_ls[n, j, 1], pos_ls[n, j, 2]
    p = parents[j]
    if p < 0:
        out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = lw, lx, ly, lz
        out_pos[n, j, 0], out_pos[n, j, 1], out_pos[n, j, 2] = tx, ty, tz
        return
    pw, px, py, pz = out_rot[n, p, 0], out_rot[n, p, 1], out_rot[n, p, 2], out_rot[n, p, 3]
    ox, oy, oz = out_pos[n, p, 0], out_pos[n, p, 1], out_pos[n, p, 2]
    out_rot[n, j, 0], out_rot[n, j, 1], out_rot[n, j, 2], out_rot[n, j, 3] = q_mul(
        pw, px, py, pz, lw, lx, ly, lz)
    dx, dy, dz = q_rotate(pw, px, py, pz, tx, ty, tz)
    out_pos[n, j, 0] = ox + dx
    out_pos[n, j, 1] = oy + dy
    out_pos[n, j, 2] = oz + dz


@njit(cache=True, inline="always")
def fk_pose(out_rot, out_pos, rot_ls, pos_ls, parents, n):
    """Every joint of pose n, parent before child."""
    for j in range(rot_ls.shape[1]):
        fk_joint(out_rot, out_pos, rot_ls, pos_ls, parents, n, j)


@njit(cache=True, fastmath=FMA)
def _fk_rows(out_rot, out_pos, rot_ls, pos_ls, parents, start, stop):
    for n in range(start, stop):
        fk_pose(out_rot, out_pos, rot_ls, pos_ls, parents, n)


@njit(cache=True, fastmath=FMA)
def fk_into(out_rot, out_pos, rot_ls, pos_ls, parents):
    """Batch FK over (N, J, 4) rotations and (N, J, 3) translations -> world (N, J, 4/3).
    float64 is the layout everywhere; float32 arrays get their own compiled specialisation
    (`python -m locomotion.bench fk` prints both throughputs)."""
    _fk_rows(out_rot, out_pos, rot_ls, pos_ls, parents, *all_rows(rot_ls.shape[0]))


@njit(cache=True, fastmath=FMA, parallel=True)
def fk_into_par(out_rot, out_pos, rot_ls, pos_ls, parents):
    """`fk_into` with the poses spread over threads (kernels/chunks.py)."""
    n = rot_ls.shape[0]
    for c in prange(num_chunks(n)):
        start, stop = chunk_rows(n, c)
        _fk_rows(out_rot, out_pos, rot_ls, pos_ls, parents, start, stop)


@njit(cache=True, fastmath=FMA)
def fk_range_into(out_rot, out_pos, rot_ls, pos_ls, parents, start, stop):
    """Recompute joints [start, stop) of every pose; joints before `start` must already be
    world-space in out_*. Parent-before-child order makes a subtree (hip -> ankle after IK) a
    contiguous range in most skeletons; otherwise pass the range that covers it."""
    for n in range(rot_ls.shape[0]):
        for j in range(start, stop):
            fk_joint(out_rot, out_pos, rot_ls, pos_ls, parents, n, j)


@njit(cache=True, fastmath=FMA)
def end_sites_into(out_pos, rot_ws, pos_ws, site_parents, site_offsets):
    """World positions (N, E, 3) of end sites from their parent joints' world transforms."""
    for n in range(rot_ws.shape[0]):
        for e in range(site_parents.shape[0]):
            p = site_parents[e]
            dx, dy, dz = q_rotate(rot_ws[n, p, 0], rot_ws[n, p, 1], rot_ws[n, p, 2], rot_ws[n, p, 3],
                                  site_offsets[e, 0], site_offsets[e, 1], site_offsets[e, 2])
            out_pos[n, e, 0] = pos_ws[n, p, 0] + dx
            out_pos[n, e, 1] = pos_ws[n, p, 1] + dy
            out_pos[n, e, 2] = pos_ws[n, p, 2] + dz
