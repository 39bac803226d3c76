"""A plan's motion for robot controllers (docs/formats.md, "Trajectories"): per AIR, a CSV at a fixed rate and a
ROS 2 `trajectory_msgs/JointTrajectory` as YAML; and one rosbag2 (rosbags, the `ros` extra) with a
`sensor_msgs/JointState` topic per AIR, for `ros2 bag play`.

The samples are every 1 / rate s from 0 to the motion's end, and every step time of the plan (so that the poses
at the waypoints are in the file exactly, not interpolated). The base is given as three more joints, `base_x`,
`base_y` (m) and `base_yaw` (rad, continuous: it is not wrapped), ahead of the arm's.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import yaml

from fpjax.files import write_text_atomic
from fpjax.planning.motion import N_CONFIG, AirMotion

BASE_JOINTS = ("base_x", "base_y", "base_yaw")
ROS_TYPES = ("sensor_msgs/msg/JointState", "std_msgs/msg/Header", "builtin_interfaces/msg/Time")
MERGE = 1e-6  # s: sample times closer than this are one (the plan's own step resolution)


def sample_times(motions: list[AirMotion], step_times: np.ndarray, rate: float) -> np.ndarray:
    """[K] s: every 1 / rate s from 0 to the last piece's end, and every step time, sorted, each once."""
    end = max([m.pieces[-1].t1 for m in motions if m.pieces] + [float(step_times[-1]) if len(step_times) else 0.0])
    steps = np.asarray(step_times, np.float64)
    grid = np.append(np.arange(int(np.floor(end * rate + 1e-9)) + 1) / rate, end)
    if len(steps):  # a grid time within MERGE of a step is that step (a controller wants times increasing)
        i = np.clip(np.searchsorted(steps, grid), 1, max(len(steps) - 1, 1))
        nearest = np.minimum(np.abs(grid - steps[i - 1]), np.abs(grid - steps[np.minimum(i, len(steps) - 1)]))
        grid = grid[nearest > MERGE]
    times = np.unique(np.concatenate([grid, steps]))
    return times[np.concatenate([[True], np.diff(times) > MERGE])]


def doing(motion: AirMotion, times: np.ndarray, labels) -> list[str]:
    """What the AIR does at each time: the tool-path's id while it lays one, else `transition`."""
    out = ["transition"] * len(times)
    for piece in motion.pieces:
        if piece.kind == "laying":
            for r in np.flatnonzero((times >= piece.t0) & (times <= piece.t1)):
                out[r] = labels[piece.path]
    return out


def write_csv(path, times, config, velocity, what, joint_names) -> None:
    """time, the 9 positions, the 9 velocities and what the AIR does, one row per sample; floats in full."""
    names = list(BASE_JOINTS) + list(joint_names)
    header = ["time"] + names + [f"{n}_velocity" for n in names] + ["doing"]
    rows = [",".join(header)]
    for t, c, v, w in zip(times, config, velocity, what):
        rows.append(",".join([repr(float(t))] + [repr(float(x)) for x in c] + [repr(float(x)) for x in v] + [w]))
    write_text_atomic(path, "\n".join(rows) + "\n")


def joint_trajectory(times, config, velocity, acceleration, joint_names) -> dict:
    """A trajectory_msgs/JointTrajectory as a dict of its fields (ROS 2 names)."""
    points = []
    for t, c, v, a in zip(times, config, velocity, acceleration):
        sec = int(np.floor(t))
        nanosec = int(round((t - sec) * 1e9))
        if nanosec == 1_000_000_000:
            sec, nanosec = sec + 1, 0
        points.append(
            {
                "positions": [float(x) for x in c],
                "velocities": [float(x) for x in v],
                "accelerations": [float(x) for x in a],
                "effort": [],
                "time_from_start": {"sec": sec, "nanosec": nanosec},
            }
        )
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "world"},
        "joint_names": list(BASE_JOINTS) + list(joint_names),
        "points": points,
    }


def write_rosbag(folder, times, states, joint_names) -> None:
    """A rosbag2 (sqlite3, version 8) in `folder`: topic /air<i>/joint_states, one sensor_msgs/JointState per
    sample, stamped with its time; states[i] = (positions [K, 9], velocities [K, 9]). Written beside and
    renamed, so a folder already there is replaced whole or not at all."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    state, header, stamp = (store.types[t] for t in ROS_TYPES)
    names = list(BASE_JOINTS) + list(joint_names)
    folder = Path(folder)
    scratch = folder.with_name(f".{folder.name}.partial")  # the bag takes its folder's name: written in one
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    partial = scratch / folder.name
    with Writer(partial, version=8) as writer:
        topics = [
            writer.add_connection(f"/air{i}/joint_states", state.__msgtype__, typestore=store)
            for i in range(len(states))
        ]
        for k, t in enumerate(times):
            ns = int(round(float(t) * 1e9))
            when = stamp(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            for topic, (position, velocity) in zip(topics, states):
                message = state(
                    header=header(stamp=when, frame_id="world"),
                    name=names,
                    position=np.asarray(position[k], np.float64),
                    velocity=np.asarray(velocity[k], np.float64),
                    effort=np.zeros(0, np.float64),
                )
                writer.write(topic, ns, store.serialize_cdr(message, state.__msgtype__))
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(partial, folder)
    os.rmdir(scratch)


def have_rosbags() -> bool:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        return False
    return True


def export(
    motions: list[AirMotion],
    step_times,
    joint_names,
    labels,
    folder,
    rate: float = 100.0,
    formats=("csv", "ros2", "rosbag"),
) -> list[str]:
    """Writes air<i>.csv and air<i>.joint_trajectory.yaml for every AIR's motion, and the rosbag2 folder
    `rosbag` (per `formats`) into `folder`; returns what it wrote."""
    folder = Path(folder)
    os.makedirs(folder, exist_ok=True)
    times = sample_times(motions, step_times, rate)
    written, states = [], []
    for i, motion in enumerate(motions):
        config, velocity, acceleration = motion.evaluate(times)[:3]
        assert config.shape[1] == N_CONFIG
        states.append((config, velocity))
        if "csv" in formats:
            path = folder / f"air{i}.csv"
            write_csv(path, times, config, velocity, doing(motion, times, labels), joint_names)
            written.append(str(path))
        if "ros2" in formats:
            path = folder / f"air{i}.joint_trajectory.yaml"
            message = joint_trajectory(times, config, velocity, acceleration, joint_names)
            dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's where built: 10x faster
            write_text_atomic(path, yaml.dump(message, Dumper=dumper, sort_keys=False, default_flow_style=None))
            written.append(str(path))
    if "rosbag" in formats:
        write_rosbag(folder / "rosbag", times, states, joint_names)
        written.append(str(folder / "rosbag"))
    return written
