"""`fpjax robot [fpjax-6dof|ROBOT.urdf]`: the chain, its joint limits and sphere model, and a PNG of a pose."""

from __future__ import annotations

import numpy as np

from fpjax.cli_args import degrees_list


def describe_robot(robot) -> str:
    """A table of the chain (every joint, fixed ones included), then the rest pose and the spheres."""
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.kinematics.fk import frames

    chain = robot.chain
    lines = [
        f"{robot.name} ({robot.source}): {chain.dof} joints, {len(chain.link_names)} links from '{chain.link_names[0]}' to '{chain.link_names[-1]}'"
    ]
    lines.append(f"  {'joint':<14} {'type':<10} {'parent -> child':<24} {'origin xyz [m]':<22} {'axis':<14} limits")
    for j, name in enumerate(chain.joint_names):
        kind = chain.joint_types[j]
        xyz = " ".join(f"{v:g}" for v in np.round(chain.origins[j][:3, 3], 6))
        axis = "-" if kind == "fixed" else " ".join(f"{v:g}" for v in np.round(chain.axes[j], 6))
        if kind == "revolute":
            limits = f"{np.degrees(chain.lower[j]):+.0f} .. {np.degrees(chain.upper[j]):+.0f} deg"
        elif kind == "prismatic":
            limits = f"{chain.lower[j]:+.3f} .. {chain.upper[j]:+.3f} m"
        else:
            limits = "-"
        link = f"{chain.link_names[j]} -> {chain.link_names[j + 1]}"
        lines.append(f"  {name:<14} {kind:<10} {link:<24} {xyz:<22} {axis:<14} {limits}")
    rest = frames(chain, np.zeros(chain.dof))
    p = np.asarray(rest["p_world_roller"])
    lines.append(
        f"rest pose: roller centre at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m from '{chain.link_names[0]}', "
        f"approach {np.round(np.asarray(rest['approach']), 3).tolist()}, roller axis {np.round(np.asarray(rest['roller_axis']), 3).tolist()}"
    )
    lines.append(
        f"roller: radius {robot.roller_radius:g} m, length {robot.roller_length:g} m; base: "
        f"{' x '.join(f'{v:g}' for v in robot.base_size)} m below '{chain.link_names[0]}'"
    )
    lines.append(reach_line(robot))
    counts = ", ".join(f"{link} {len(s)}" for link, s in robot.sphere_model.spheres.items())
    lines.append(
        f"spheres: {robot.sphere_model.count} ({counts}); {len(robot.spheres.self_pairs)} sphere pairs checked for "
        f"self-collision, {len(robot.sphere_model.ignore)} link pairs ignored"
    )
    return "\n".join(lines)


def reach_line(robot) -> str:
    """How fpjax reaches with the arm (kinematics/reach.py, ik.py): its wrist, stretch and fold, the
    shoulder's offset from joint 1's axis, and which inverse kinematics it gets."""
    from fpjax.kinematics.ik import STARTS
    from fpjax.kinematics.reach import ArmReach

    arm = ArmReach.of(robot)
    if arm.tool > 0:
        wrist = f"a spherical wrist, the roller's centre {arm.tool:.3f} m beyond it"
    else:
        wrist = "no spherical wrist (measured to the roller's centre)"
    fold = f", fold {arm.nearest:.3f} m" if arm.nearest > 0 else ""
    ik = "closed form" if arm.closed_form else f"numerical ({STARTS}-lane multi-start)"
    return (
        f"reach: {wrist}; stretch {arm.farthest:.3f} m{fold} from the shoulder, "
        f"{arm.offset:.3f} m off joint 1's axis; inverse kinematics: {ik}"
    )


def cmd_robot(args) -> int:
    from fpjax.errors import InputError
    from fpjax.kinematics.robots import load_robot
    from fpjax.viewer.robot_plot import plot_robot

    robot = load_robot(args.robot, spheres=args.spheres)
    print(describe_robot(robot))
    q = None
    if args.joints is not None:
        if len(args.joints) != robot.chain.dof:
            raise InputError("--joints", None, f"expected {robot.chain.dof} values (degrees)", args.joints)
        kinds = [robot.chain.joint_types[j] for j in robot.chain.movable]
        q = np.array([np.radians(v) if k == "revolute" else v for v, k in zip(args.joints, kinds)])
    output = args.output or f"{robot.name}.png"
    plot_robot(robot, output, q=q, title=f"{robot.name}" + (" at rest" if q is None else f" at {args.joints}"))
    print(f"wrote {output}")
    return 0


def add_robot_parser(sub) -> None:
    p = sub.add_parser("robot", help="print a robot's chain, joint limits and spheres; draw it (PNG)")
    p.add_argument("robot", nargs="?", default="fpjax-6dof", metavar="fpjax-6dof|ROBOT.urdf")
    p.add_argument("--spheres", help="sphere file (JSON or YAML; default: ROBOT.spheres.yml beside the URDF)")
    p.add_argument(
        "--joints",
        type=degrees_list("0,30,60,0,45,0"),
        help="draw this configuration: degrees (metres for prismatic joints), comma-separated",
    )
    p.add_argument("-o", "--output", help="PNG to write (default: NAME.png)")
    p.set_defaults(run=cmd_robot)
