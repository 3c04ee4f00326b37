#!/usr/bin/env python3
"""Decodes a pwm-plan MCAP export with Foxglove's `mcap` and `mcap-ros2-support` (which build
their decoders from the ros2msg schemas embedded in the file) and compares every point with
the CSV of the same plan, to the last bit.

    pip install mcap mcap-ros2-support
    python3 check_mcap.py PLAN.mcap PLAN.csv
"""
import csv
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(mcap_path, csv_path):
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    by_topic = {}
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, ros in reader.iter_decoded_messages(log_time_order=False):
            by_topic.setdefault(channel.topic, []).append((message, ros))
    (_, traj), = by_topic["/pwm_plan/trajectory"]
    (_, path), = by_topic["/pwm_plan/nozzle_path"]
    states = by_topic["/pwm_plan/print_state"]
    arm = traj.joint_trajectory
    base = traj.multi_dof_joint_trajectory
    n = len(rows)
    assert len(arm.points) == len(base.points) == len(path.poses) == len(states) == n, n
    names = arm.joint_names
    for k, row in enumerate(rows):
        t = float(row["t"])
        ns = round(t * 1e9)
        p, b, pose = arm.points[k], base.points[k], path.poses[k]
        message, state = states[k]
        assert message.log_time == ns and message.sequence == k
        assert p.time_from_start.sec * 10**9 + p.time_from_start.nanosec == ns
        assert state.t == t and state.base_yaw == float(row["base_theta"])
        for i, j in enumerate(names):
            assert p.positions[i] == float(row[j]), (k, j)
            assert p.velocities[i] == float(row[j + "_vel"]), (k, j)
        tf, tw = b.transforms[0], b.velocities[0]
        assert tf.translation.x == float(row["base_x"]) and tf.translation.y == float(row["base_y"])
        yaw = 2 * math.atan2(tf.rotation.z, tf.rotation.w) - float(row["base_theta"])
        assert abs(yaw / math.tau - round(yaw / math.tau)) < 1e-12, k
        assert tw.linear.x == float(row["base_x_vel"]) and tw.angular.z == float(row["base_theta_vel"])
        q = pose.pose.position
        assert (q.x, q.y, q.z) == tuple(float(row[c]) for c in ("nozzle_x", "nozzle_y", "nozzle_z"))
        assert state.layer == int(row["layer"]) and state.contour == int(row["contour"])
        assert state.extruding == (row["extruding"] == "1")
    (_, description), = by_topic["/robot_description"]
    print(f"{mcap_path}: {n} samples agree with {csv_path}; URDF {len(description.data)} chars")


if __name__ == "__main__":
    main(*sys.argv[1:])
