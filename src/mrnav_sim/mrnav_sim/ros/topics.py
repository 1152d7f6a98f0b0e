"""Topic names and QoS profiles of the mrnav graph, in one place for every node.

Per-robot topics are *relative* names resolved in the robot's namespace
(``/<robot>/odom``...), so the same controller runs N times by namespace only.

=========================  ==============================  ===========================  ==================
topic                      type                            QoS                          frame / units
=========================  ==============================  ===========================  ==================
/<robot>/plan              nav_msgs/Path                   reliable, transient local, 1 map; stamps = sim time to be there
/<robot>/odom              nav_msgs/Odometry               reliable, volatile, 2000 (*) map -> <robot>/base_link; m, rad, m/s, rad/s
/<robot>/ground_truth      nav_msgs/Odometry               reliable, volatile, 2000 (*) as odom, the true pose (differs with odometry drift)
/<robot>/wheel_cmd         mrnav_msgs/WheelVelocities      reliable, volatile, 2000 (*) <robot>/base_link; m/s
/<robot>/tracking_error    mrnav_msgs/TrackingError        reliable, volatile, 2000 (*) robot and map frame; m, rad
/<robot>/controller_status mrnav_msgs/ControllerStatus     reliable, transient local, 1 -
/mrnav/obstacles           visualization_msgs/MarkerArray  reliable, transient local, 1 map; m
/map                       nav_msgs/OccupancyGrid          reliable, transient local, 1 map; m (a scenario with a map)
/mrnav/sim_status          mrnav_msgs/SimStatus            reliable, volatile, 100      -
/mrnav/fleet_step          mrnav_msgs/FleetStep            reliable, volatile, 2000     map; m, rad, m/s
/mrnav/fleet_steps         mrnav_msgs/FleetStepBatch       reliable, volatile, 2000     as fleet_step, the records since the last status
/mrnav/planner_progress    std_msgs/String                 reliable, transient local, 1 - (one line about once a second)
/clock                     rosgraph_msgs/Clock             reliable, volatile, 2000 (*) sim time
=========================  ==============================  ===========================  ==================

(*) the publishers' history (``RECORD``); the subscriptions of those topics keep ``STREAM`` (100) or their own.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

PLAN = "plan"
ODOM = "odom"
GROUND_TRUTH = "ground_truth"
WHEEL_CMD = "wheel_cmd"
CMD_VEL = "cmd_vel"  # geometry_msgs/Twist: the wheel command as body velocities, while anyone subscribes
TRACKING_ERROR = "tracking_error"
CONTROLLER_STATUS = "controller_status"
OBSTACLES = "/mrnav/obstacles"
SIM_STATUS = "/mrnav/sim_status"
FLEET_STEP = "/mrnav/fleet_step"
# mrnav_msgs/FleetStepBatch: the same records, those since the previous /mrnav/sim_status in one message (for
# observers that need every record but not each at once: a split graph's launchers); not in GLOBAL_TOPICS
# (not recorded in the bag: it repeats /mrnav/fleet_step)
FLEET_STEPS = "/mrnav/fleet_steps"
PLANNER_PROGRESS = "/mrnav/planner_progress"
# std_msgs/String, latched, one sample per publisher (LATCHED_EACH): in a graph split over hosts, a launcher
# that does not run the simulator says here (data: its id) that it has every plan and its controllers are ready
LAUNCHER_READY = "/mrnav/launcher_ready"
SIM_START_SERVICE = "/mrnav/sim/start"
SIM_PAUSE_SERVICE = "/mrnav/sim/pause"  # std_srvs/Trigger: pause at the start of the next step
GOAL_POSE = "goal_pose"  # geometry_msgs/PoseStamped, relative: a goal like the action's, no feedback
NAVIGATE_ACTION = "navigate_to_pose"  # mrnav_msgs/action/NavigateToPose, relative
TF = "/tf"  # tf2_msgs/TFMessage: map -> <robot>/base_link of every robot, once a step, while anyone subscribes
MAP_FRAME = "map"
MAP = "/map"  # nav_msgs/OccupancyGrid, latched: the scenario's map (only when it has one), as map_server's


ROBOT_TOPICS = (PLAN, ODOM, WHEEL_CMD, TRACKING_ERROR, CONTROLLER_STATUS)
"""The per-robot topics, relative to the robot's namespace."""
GLOBAL_TOPICS = ("/clock", OBSTACLES, SIM_STATUS, FLEET_STEP)
"""The graph-wide topics."""


def graph_topics(robots) -> list[str]:
    """Every documented topic the graph of these robots publishes, fully qualified (``/rosout`` aside)."""
    return [*GLOBAL_TOPICS, *(f"/{r}/{t}" for r in robots for t in ROBOT_TOPICS)]


def base_frame(robot: str) -> str:
    """The robot's body frame id, ``<robot>/base_link``."""
    return f"{robot}/base_link"


LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Reliable + transient local, depth 1: late joiners get the last message (plans, obstacles, status)."""

LATCHED_EACH = QoSProfile(
    depth=64,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Reliable + transient local, depth 64: a subscriber keeps the last message of each of up to 64 publishers of one
topic (depth 1 would keep one for all of them)."""

STREAM = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Reliable + volatile, depth 100: the subscriptions of per-step data (odometry, commands, errors) and the
simulator's status (one every ``status_every`` steps). Their publishers keep ``RECORD``: a reader's history holds
what it has received and not yet taken, a writer's what some reader has not acknowledged yet."""

TF_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""``/tf``'s: what tf2_ros's broadcasters and listeners use (``DynamicBroadcasterQoS``, ``DynamicListenerQoS``)."""

RECORD = QoSProfile(
    depth=2000,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Reliable + volatile, depth 2000: step records that a logger must not lose when it falls behind. A composed
graph runs the paper mission at about 600 steps per second: with depth 100 the launcher lost records when it
fell 0.2 s behind on a loaded machine.

Also the publishers' history of every per-step topic a bag recorder may take one by one (``/clock``, each robot's
``odom``, ``ground_truth``, ``wheel_cmd``, ``tracking_error``). When the reader's process does not run for a while
(the launcher on a loaded machine), its transport queue fills and later samples are dropped on the way; the writer
repairs them once the reader answers again, but only from what its history still holds (a volatile writer keeps
only samples some reader has not acknowledged, so a deep history costs memory only while one lags). At depth 10
(``/clock``) and 100 a bag lost up to hundreds of steps of them in a stall of 0.35 to 1 s; at 2000 none
(``tests/test_stalled_recorder.py``, docs/benchmarks/graph.md "Missions beyond 2000 steps")."""
