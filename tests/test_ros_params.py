"""The nodes' parameters as a ROS command line gives them: a float parameter given an integer (``-p
command_deadline:=2`` for ``2.0``, the commonest slip) is taken as that float, and a value of another type is refused
with a ValueError naming the parameter (one line and exit 2 from the nodes). rclpy's own type check ended every
node in a traceback on the integer."""
from __future__ import annotations

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from mrnav_controller.controller_config import ControllerConfig
from mrnav_sim.ros.ros_params import declare_config
from mrnav_sim.sim.sim_config import SimConfig


def _node(context, **overrides):
    return Node("params_test", context=context,
                parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_an_integer_for_a_float_parameter_is_that_float(rclpy_context):
    node = _node(rclpy_context, scenario="s.yaml", command_deadline=2, realtime_factor=3)
    try:
        cfg = declare_config(node, SimConfig)
        assert cfg.command_deadline == 2.0 and isinstance(cfg.command_deadline, float)
        assert cfg.realtime_factor == 3.0
        assert node.get_parameter("command_deadline").value == 2
    finally:
        node.destroy_node()


@pytest.mark.parametrize("cls,overrides,message", [
    (SimConfig, {"command_deadline": "soon"}, "parameter 'command_deadline' must be float, got 'soon'"),
    (SimConfig, {"autostart": 1}, "parameter 'autostart' must be bool, got 1"),
    (ControllerConfig, {"goal_tolerance": True}, "parameter 'goal_tolerance' must be float, got True"),
])
def test_a_value_of_another_type_is_refused_naming_the_parameter(rclpy_context, cls, overrides, message):
    node = _node(rclpy_context, **overrides)
    try:
        with pytest.raises(ValueError) as err:
            declare_config(node, cls)
        assert message in str(err.value)
    finally:
        node.destroy_node()
