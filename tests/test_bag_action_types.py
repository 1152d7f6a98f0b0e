"""Action topics in the bag: the feedback message type rosidl implies from the .action file (no ROS graph).

``/<robot>/navigate_to_pose/_action/feedback`` carries ``mrnav_msgs/action/NavigateToPose_FeedbackMessage``,
a type with no ``.msg`` file; the status topic carries the standard ``action_msgs/msg/GoalStatusArray``. A
message serialised by rclpy is written to a bag with mrnav's writer and read back with the ``rosbags``
reader alone, from the definitions stored in the bag.
"""
from __future__ import annotations

import pytest

from mrnav_sim.record.bag_types import UnknownMessageType, ament_prefixes, definition_text, ensure_type, make_typestore

FEEDBACK = "mrnav_msgs/action/NavigateToPose_FeedbackMessage"


def test_feedback_message_type_is_registered_from_the_action_file():
    text = definition_text(FEEDBACK, ament_prefixes())
    assert text.splitlines() == ["unique_identifier_msgs/msg/UUID goal_id",
                                 "mrnav_msgs/msg/NavigateToPose_Feedback feedback"]
    store = make_typestore()
    ensure_type(store, FEEDBACK)
    fields = dict(store.fielddefs["mrnav_msgs/msg/NavigateToPose_Feedback"][1])
    assert {"current_pose", "distance_remaining", "estimated_time_remaining", "navigation_time",
            "controller_state"} <= set(fields)
    with pytest.raises(UnknownMessageType):
        ensure_type(store, "mrnav_msgs/action/NoSuchAction_FeedbackMessage")


def test_feedback_and_status_messages_round_trip_through_a_bag(tmp_path):
    from action_msgs.msg import GoalStatus, GoalStatusArray
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader

    from mrnav_sim.inspect.cli import import_message_class
    from mrnav_sim.record.bag_file import BagWriter

    cls = import_message_class(FEEDBACK)
    msg = cls()
    msg.goal_id.uuid = list(range(16))
    msg.feedback.current_pose.header.frame_id = "map"
    msg.feedback.current_pose.pose.position.x = 1.25
    msg.feedback.distance_remaining = 3.5
    msg.feedback.controller_state = 2
    status = GoalStatusArray(status_list=[GoalStatus(status=GoalStatus.STATUS_EXECUTING)])
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/robot1/navigate_to_pose/_action/feedback", FEEDBACK)
    writer.add_topic("/robot1/navigate_to_pose/_action/status", "action_msgs/msg/GoalStatusArray")
    writer.write("/robot1/navigate_to_pose/_action/feedback", 1, bytes(serialize_message(msg)))
    writer.write("/robot1/navigate_to_pose/_action/status", 2, bytes(serialize_message(status)))
    writer.close()
    with AnyReader([tmp_path / "bag"]) as reader:  # no default type store: definitions come from the bag
        got = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types["/robot1/navigate_to_pose/_action/feedback"] == FEEDBACK
    fb = got["/robot1/navigate_to_pose/_action/feedback"]
    assert list(fb.goal_id.uuid) == list(range(16))
    assert fb.feedback.current_pose.pose.position.x == 1.25 and fb.feedback.distance_remaining == 3.5
    assert fb.feedback.current_pose.header.frame_id == "map" and fb.feedback.controller_state == 2
    assert got["/robot1/navigate_to_pose/_action/status"].status_list[0].status == GoalStatus.STATUS_EXECUTING
