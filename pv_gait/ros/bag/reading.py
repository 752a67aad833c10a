"""A recorded run, from the bag alone, as a step log.

The messages are decoded with rclpy's deserializer and read with the
contract's parsers; the step log computes the reward with the same function as
the learner (odometry difference, -50 when vetoed), so the numbers are the
run's own.
"""

from __future__ import annotations

from pathlib import Path

from pv_gait.core.steplog import StepLog
from pv_gait.ros.bag.rosbag import BagError, read_messages


def load_run(bag: "str | Path") -> StepLog:
    """Decode the contract topics of a bag into a StepLog (the first message of a step wins);
    ``rejected`` counts the messages that could not be read."""
    from rclpy.serialization import deserialize_message

    from pv_gait.ros import contract

    run = StepLog()
    topics = {contract.ODOMETRY, contract.STABILITY, contract.JOINT_STATES, contract.LEG_COMMANDS, contract.FEATURES}
    found = False
    for item in read_messages(bag, topics):
        found = True
        try:
            msg = deserialize_message(item.data, contract.TOPIC_TYPES[item.topic])
            if item.topic == contract.ODOMETRY:
                run.add_odometry(*contract.parse_odometry(msg))
            elif item.topic == contract.STABILITY:
                report = contract.parse_stability(msg)
                run.add_stability(report.step, report.vetoed, report.episode_start)
            elif item.topic == contract.JOINT_STATES:
                legs = contract.parse_joint_states(msg)
                run.add_joint_states(legs.step, legs.in_air)
            elif item.topic == contract.LEG_COMMANDS:
                run.add_command(*contract.parse_command(msg))
            else:
                if not run.feature_names:
                    run.feature_names = tuple(msg.name)
                run.add_features(*contract.parse_features(msg, run.feature_names))
        except (contract.ContractError, ValueError, TypeError, AttributeError):
            run.rejected += 1
    if not found:
        raise BagError(f"{bag} holds none of the pv_gait topics")
    return run


def leg_states(bag: "str | Path", first: int, last: int) -> dict:
    """The robot's measured leg states (pv_gait.ros.contract.LegStates) of the steps
    ``first``..``last`` of a bag, the first message of a step winning; unreadable ones
    are left out."""
    from rclpy.serialization import deserialize_message

    from pv_gait.ros import contract

    out: dict = {}
    for item in read_messages(bag, {contract.JOINT_STATES}):
        try:
            legs = contract.parse_joint_states(deserialize_message(item.data, contract.TOPIC_TYPES[item.topic]))
        except (contract.ContractError, ValueError, TypeError, AttributeError):
            continue
        if first <= legs.step <= last:
            out.setdefault(legs.step, legs)
    return out
