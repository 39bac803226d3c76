"""How far the arm reaches: a cheap, exact-in-geometry test of whether a base can lay a waypoint.

A 6R arm puts its wrist anywhere between a nearest and a farthest distance from the shoulder (joint 2):
the farthest no more than its links' lengths end to end, the nearest, for a spherical wrist, with the
elbow at its joint limit (law of cosines). With a spherical wrist (fpjax-6dof's: joints 4, 5 and 6 meet
at joint 5, the roller's centre on the approach line through it) the roller's centre sits `tool` beyond
the wrist along the approach vector z_R; for any other arm the "wrist" is the roller's centre itself
(tool 0). On a waypoint with normal n and laying direction x_S, the roller's axis y_R is fixed (n x x_S,
Eq. 21) and z_R may only pitch about it, up to the approach limit from -n: so the wrist lies on an arc
of radius `tool` about the roller's centre, in the plane normal to y_R. A base reaches the waypoint
(ignoring collisions and the other joints' limits) when some point of that arc is within the annulus
about the shoulder. Where the shoulder is off joint 1's axis (`offset`), the tests that do not know
joint 1 measure from the shoulder's foot on that axis and widen the annulus by the offset.

`wrist_range` gives the nearest and farthest point of the arc from the shoulder in closed form, for numpy
(Stage 1's reach mask for fixed bases) and jax (Stage 2's reach rows while a base is placed).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from fpjax.kinematics.chain import Chain
from fpjax.kinematics.fk import rest_transforms
from fpjax.kinematics.robots import Robot
from fpjax.kinematics.roller import laying_directions

REACH_FRACTION = 0.97  # of the arm's stretch (and 1/0.97 of its fold) that planning counts on
JOINT_MARGIN = np.radians(2.0)  # inside joints 2, 3 and 5's limits, for Stage 1's reach mask
NUMERICAL_PITCHES = 13  # pitches `joint_reach` samples for an arm without the closed form (a batched solve)


@dataclass(frozen=True)
class ArmReach:
    shoulder: np.ndarray  # [3] the shoulder (joint 2) in the base_top frame at the zero pose
    upper: float  # m shoulder to elbow
    forearm: float  # m elbow to wrist (at the zero pose)
    tool: float  # m wrist to the roller's centre, along z_R (0: the wrist is the roller's centre)
    nearest: float  # m shoulder to wrist, the elbow at its limit (0 where not known: no bound)
    farthest: float  # m shoulder to wrist at most (the links' lengths end to end)
    shoulder_link: int  # index of the shoulder's link in the chain
    joint_lower: np.ndarray  # [dof] rad: the joint limits (joint 2 tilts the upper arm from vertical, 3 bends
    joint_upper: np.ndarray  # the elbow, 5 the wrist; 4 and 6 turn about the tool's axis)
    wrist_link: int = -1  # the link whose origin is the wrist (the roller's when the wrist is not spherical)
    offset: float = 0.0  # m the shoulder's distance from joint 1's axis
    axis_point: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [3] the shoulder's foot on that axis
    chain: Chain | None = field(default=None, repr=False, compare=False)
    closed_form: bool = True  # kinematics/arm_ik.py's closed form holds (kinematics/ik.py checks it)

    @classmethod
    def of(cls, robot: Robot) -> ArmReach:
        """From the zero pose: the shoulder is joint 2's child link, the elbow joint 3's, the wrist joint 5's
        when joints 4, 5 and 6 meet there with the roller's centre on the approach line through it (a
        spherical wrist), else the roller's centre itself (tool 0, no nearest bound)."""
        from fpjax.kinematics.ik import closed_form_fits

        chain = robot.chain
        children = [j + 1 for j in chain.movable]
        shoulder, elbow, wrist = children[1], children[2], children[4]
        rest = rest_transforms(chain)
        p = rest[:, :3, 3]
        axes = np.stack([rest[j + 1, :3, :3] @ chain.axes[j] for j in chain.movable])  # world, at zero

        def off_line(point, origin, axis):
            return float(np.linalg.norm(np.cross(point - origin, axis)))

        approach = rest[-1, :3, 2]
        spherical = (
            off_line(p[wrist], p[children[3]], axes[3]) < 1e-9
            and off_line(p[wrist], p[children[5]], axes[5]) < 1e-9
            and off_line(p[-1], p[wrist], approach) < 1e-9
        )
        if not spherical:
            wrist = len(p) - 1
        a = float(np.linalg.norm(p[elbow] - p[shoulder]))
        b = float(np.linalg.norm(p[wrist] - p[elbow]))
        # Between consecutive joints' origins each link is rigid: their lengths bound the stretch.
        origins = [p[c] for c in children[2:] if c <= wrist] + ([p[wrist]] if wrist not in children else [])
        farthest = a + float(sum(np.linalg.norm(np.diff(np.stack(origins), axis=0), axis=1)))
        tool = float(np.linalg.norm(p[-1] - p[wrist]))
        bend = min(np.pi, max(abs(chain.dof_lower[2]), abs(chain.dof_upper[2])))
        nearest = float(np.sqrt(a * a + b * b + 2 * a * b * np.cos(bend))) if spherical else 0.0
        foot = p[children[0]] + np.dot(p[shoulder] - p[children[0]], axes[0]) * axes[0]
        lower, upper = np.array(chain.dof_lower, float), np.array(chain.dof_upper, float)
        arm = cls(
            p[shoulder], a, b, tool, nearest, farthest, shoulder, lower, upper,
            wrist_link=wrist, offset=float(np.linalg.norm(p[shoulder] - foot)), axis_point=foot, chain=chain,
        )  # fmt: skip
        return dataclasses.replace(arm, closed_form=closed_form_fits(arm))


def arc_frames(waypoints, normals, directions, lift: float) -> np.ndarray:
    """[M, 3, 3]: per waypoint (the roller's centre, n, e) with e = y_R x n: the wrist arc is
    centre + tool (cos(phi) n + sin(phi) e), |phi| <= the approach limit. `lift`: the centre's height
    above the waypoint along n (radius less the deformation)."""
    w, n, d = (np.asarray(v, np.float64) for v in (waypoints, normals, directions))
    y = np.cross(n, d)
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    e = np.cross(y, n)
    return np.stack([w + lift * n, n, e], axis=-2)


def wrist_range(shoulder, frames, tool: float, max_pitch: float, xp=np):
    """(nearest, farthest) distance from `shoulder` [..., 3] to the wrist arcs of `frames` [..., 3, 3]."""
    s = shoulder - frames[..., 0, :]
    a = xp.sum(s * frames[..., 1, :], axis=-1)
    b = xp.sum(s * frames[..., 2, :], axis=-1)
    s2 = xp.sum(s * s, axis=-1)
    theta = xp.arctan2(b, a)  # where the shoulder is seen in the arc's plane, from n

    def dist(phi):
        return xp.sqrt(xp.maximum(s2 + tool * tool - 2 * tool * (a * xp.cos(phi) + b * xp.sin(phi)), 0.0) + 1e-18)

    away = xp.arctan2(-b, -a)
    near = dist(xp.clip(theta, -max_pitch, max_pitch))
    far = xp.maximum(xp.maximum(dist(-max_pitch), dist(max_pitch)), dist(xp.clip(away, -max_pitch, max_pitch)))
    return near, far


def within_reach(arm: ArmReach, base, base_z: float, frames, max_pitch: float, fraction: float = 1.0) -> bool:
    """Whether every wrist arc of `frames` [M, 3, 3] lies partly within `fraction` of the arm's stretch and
    fold from a base at pose `base` (x, y, yaw) with base_top at height base_z. At fraction 1 a False is
    certain: no joint angles reach that tool-path from there."""
    c, s = np.cos(base[2]), np.sin(base[2])
    sx, sy, sz = arm.axis_point  # the shoulder's foot on joint 1's axis: the shoulder is `offset` from it
    foot = np.array([base[0] + c * sx - s * sy, base[1] + s * sx + c * sy, base_z + sz])
    near, far = wrist_range(foot, frames, arm.tool, max_pitch)
    return bool(np.all((near <= fraction * arm.farthest + arm.offset) & (far >= arm.nearest / fraction - arm.offset)))


def beyond_every_base(arm: ArmReach, base_z: float, frames, max_pitch: float) -> bool:
    """Whether some wrist arc of `frames` [M, 3, 3] lies wholly farther above or below the shoulder than
    the arm's stretch: then no base pose at height base_z (anywhere, any yaw) reaches that tool-path."""
    z = base_z + arm.axis_point[2]  # joint 1's axis is vertical: the shoulder turns at this height
    c, n, e = frames[..., 0, 2], frames[..., 1, 2], frames[..., 2, 2]
    # The arc's height c + tool (cos(phi) n + sin(phi) e) = c + tool r cos(phi - alpha), |phi| <= max_pitch.
    r, alpha = np.hypot(n, e), np.arctan2(e, n)
    ends = np.stack([np.cos(-max_pitch - alpha), np.cos(max_pitch - alpha)], axis=-1)
    top = np.where(np.abs(alpha) <= max_pitch, 1.0, ends.max(axis=-1))  # cos at alpha, inside the range
    bottom = np.where(np.abs(np.pi - np.abs(alpha)) <= max_pitch, -1.0, ends.min(axis=-1))
    high, low = c + arm.tool * r * top, c + arm.tool * r * bottom
    gap = np.maximum(np.maximum(low - z, z - high), 0.0)
    return bool(np.any(gap > arm.farthest + arm.offset))


def reachable_toolpaths(
    instance,
    robot: Robot,
    base_tops,
    max_pitch_deg: float = 45.0,
    lift: float | None = None,
    fraction=REACH_FRACTION,
    margin=JOINT_MARGIN,
) -> np.ndarray:
    """[n, N] bool: every waypoint of tool-path k within reach of an arm whose base_top is at
    `base_tops[i]` (x, y, z; any yaw: joint 1 turns the arm): the wrist within `fraction` of the stretch
    and fold and joints 2, 3 and 5 `margin` rad inside their limits (`joint_reach`)."""
    arm = ArmReach.of(robot)
    lift = robot.roller_radius if lift is None else lift
    shoulders = np.asarray(base_tops, np.float64).reshape(-1, 3) + arm.shoulder  # at yaw 0: joint 1 turns
    out = np.zeros((len(shoulders), instance.n_paths), bool)
    for k in range(instance.n_paths):
        m = int(instance.waypoint_mask[k].sum())
        w, n = instance.waypoints[k, :m], instance.normals[k, :m]
        frames = arc_frames(w, n, laying_directions(w, n), lift)  # once per tool-path, for every base
        reach = joint_reach(arm, shoulders, frames, np.radians(max_pitch_deg), fraction, margin)
        out[:, k] = reach.all(axis=1)
    return out


def joint_reach(
    arm: ArmReach, shoulders, frames, max_pitch: float, fraction: float = 1.0, margin: float = 0.0, samples: int = 91
):
    """[B, M] bool: from a base_top whose shoulder is at `shoulders[b]` (any yaw: joint 1 turns the arm),
    some pitch of the roller on waypoint m has joint angles (`ik.roller_solutions`) with the wrist
    within `fraction` of the stretch and fold, joints 2, 3 and 5 `margin` rad inside their limits and
    joints 4 and 6 within theirs. Collisions are not checked. The pitch is sampled (`samples` over
    [-max_pitch, max_pitch]), so a window narrower than a sample step can be missed: for planning
    margins, not for certainties (`within_reach` is certain)."""
    from fpjax.kinematics.ik import BENDS, roller_solutions

    shoulders = np.asarray(shoulders, np.float64).reshape(-1, 1, 3)
    frames = np.asarray(frames, np.float64)
    local = np.repeat(frames[None], len(shoulders), axis=0)
    local[..., 0, :] += arm.shoulder - shoulders  # the roller's centre in each base_top frame
    if not arm.closed_form:
        samples = min(samples, NUMERICAL_PITCHES)
    q, distance = roller_solutions(arm, local, np.linspace(-max_pitch, max_pitch, samples))
    stretch = (distance <= fraction * arm.farthest) & (distance >= arm.nearest / fraction)
    margins = np.where(np.isin(np.arange(len(arm.joint_lower)), BENDS), margin, 0.0)
    within = np.all((q >= arm.joint_lower + margins) & (q <= arm.joint_upper - margins), axis=-1)
    return np.any(stretch & within, axis=(-1, -2))


def fixed_base_reach(instance, robot: Robot, bases) -> tuple[np.ndarray, list[str]]:
    """Stage 1's constraint for fixed bases: ([n, N] bool, AIR i may lay tool-path k; the ids of the
    tool-paths no base reaches). Those are left open to every AIR (no allocation could honour them; Stage 2
    names them as unreached). An instance without normals constrains nothing."""
    n = len(bases)
    if instance.normals is None:
        return np.ones((n, instance.n_paths), bool), []
    mask = reachable_toolpaths(instance, robot, bases)
    nobody = ~mask.any(axis=0)
    mask[:, nobody] = True
    return mask, [instance.ids[k] for k in np.flatnonzero(nobody)]
