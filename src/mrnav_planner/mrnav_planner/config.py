"""The planner's parameters, declared once (see :mod:`mrnav_sim.model.config_schema`).

One frozen dataclass, validated in ``__post_init__``, used by the library
(:func:`mrnav_planner.planner.plan`), the ``plan`` command and the node
(through :func:`mrnav_sim.ros.ros_params.declare_config`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from mrnav_sim.model.config_schema import check_choices, param


MAX_POLYNOMIAL_DEGREE = 30  # a polynomial_degree above it is refused (degree 60: numpy's RankWarning)


@dataclass(frozen=True)
class PlannerConfig:
    """QOPSO planner parameters. Lengths in metres, times in seconds."""

    # Quarter orbits (the cell decomposition, see quarter_orbits.py)
    qo_radius_step: float = field(default=0.1, metadata=param(
        "radial step between two quarter orbits around the goal; arc length of one quarter-orbit cell", "m"))
    qo_refinements: int = field(default=1, metadata=param(
        "how many times the quarter-orbit search is retried with the radius step halved when it finds no path"))
    # PSO (Eqs. 4 and 5, Table 2 of the paper)
    pso_inertia: float = field(default=0.751, metadata=param("inertia weight w of Eq. 4 (paper Table 2: 0.751)"))
    pso_c1: float = field(default=1.75, metadata=param("cognitive acceleration c1 of Eq. 4 (paper: 1.75)"))
    pso_c2: float = field(default=1.75, metadata=param("social acceleration c2 of Eq. 4 (paper: 1.75)"))
    pso_particles: int = field(default=30, metadata=param("number of particles in the swarm"))
    pso_max_iterations: int = field(default=50, metadata=param("maximum PSO iterations (paper: 50)"))
    pso_patience: int = field(default=8, metadata=param(
        "stop when the best cost improved by less than pso_tolerance for this many iterations"))
    pso_tolerance: float = field(default=1e-4, metadata=param("relative improvement counted as progress"))
    pso_bound: float = field(default=0.3, metadata=param(
        "half width of the square around each quarter-orbit waypoint within which PSO moves it", "m"))
    pso_penalty: float = field(default=100.0, metadata=param(
        "collision penalty weight of the fitness, per metre of clearance deficit summed over samples", "1"))
    # Inflated-obstacle model used for the search, PSO check and tightening
    polygon_sides: int = field(default=32, metadata=param(
        "sides of the circumscribed polygon that approximates a circle of radius + clearance (from outside)"))
    margin: float = field(default=0.002, metadata=param(
        "extra distance kept beyond radius + clearance by the planner's own obstacle model", "m"))
    # Reference curve and timing
    smoothing: str = field(default="spline", metadata=param(
        "reference curve: arc-length spline or polynomial y(x) (Eqs. 14-18; falls back to spline)", "",
        ("spline", "polynomial")))
    polynomial_degree: int = field(default=6, metadata=param("maximum degree of the polynomial y(x) option"))
    ramp_time: float = field(default=1.0, metadata=param(
        "duration of the smooth (raised-cosine) speed ramps at start and stop", "s"))
    max_wheel_acceleration: float = field(default=0.5, metadata=param(
        "largest wheel acceleration a reference's turns may ask: where a tight turn at the nominal speed would "
        "change a wheel speed faster (a detour's corner), the reference drives it slower (path/corner_speed.py); "
        "0: no limit", "m/s^2"))
    # Turns in place (start and goal yaw, see path/turns.py)
    turn_threshold: float = field(default=0.5, metadata=param(
        "a robot whose start yaw differs from its path's first direction by more than this turns in place "
        "first (a goal yaw is always reached by a final turn in place)", "rad"))
    start_along_heading: bool = field(default=True, metadata=param(
        "a robot whose start yaw is off its path's first direction by at most turn_threshold leaves along its heading "
        "and bends onto the path (a spline clamped to the start heading, kept where it keeps the clearance): no "
        "heading step at the start; false: the reference starts along the path and the controller closes the offset "
        "on the move (a step of the wheel commands from rest)"))
    turn_rate: float = field(default=1.0, metadata=param(
        "peak turn rate of a turn in place (lowered to keep the wheels within max_wheel_speed and "
        "max_acceleration), with raised-cosine ramps of ramp_time", "rad/s"))
    # Several robots
    delay_step: float = field(default=0.5, metadata=param(
        "increment of a robot's start delay when its timed path conflicts with an earlier robot", "s"))
    max_delay: float = field(default=120.0, metadata=param(
        "start_delays: largest start delay tried; space_time: longest total wait beyond the solo duration "
        "(at least the solo duration itself)", "s"))
    coordination: str = field(default="space_time", metadata=param(
        "how robots keep apart: space_time (waits, speed changes, detours, priority changes; see "
        "coordination.py) or start_delays (the former planner: start delays and re-planning only)", "",
        ("space_time", "start_delays")))
    max_acceleration: float = field(default=0.25, metadata=param(
        "largest acceleration of a coordinated reference (speed changes and stops along the path)", "m/s^2"))
    detour_gain: float = field(default=1.0, metadata=param(
        "a detour replaces the first-choice path only when it arrives at least this much earlier", "s"))
    detour_offset: float = field(default=0.4, metadata=param(
        "sideways offset of a detour's via point from where the robot would meet another or wait; half, "
        "2, 3 and 4.5 times it and 2 radii + clearance (a passing lane) are tried too", "m"))
    max_reorders: int = field(default=12, metadata=param(
        "how many times a robot that cannot be placed is moved to the front of the priority order"))
    order_rounds: int = field(default=3, metadata=param(
        "space_time: when the fleet plan's sum of arrival times exceeds 1.15 x the sum of solo durations, "
        "up to this many more priority orders, each with the robot that waited longest moved to the front "
        "(kept when it beats the plan in hand); 0: none"))
    neighbourhood_rounds: int = field(default=24, metadata=param(
        "space_time: rounds of large neighbourhood search on the finished fleet plan (fleet/neighbourhood.py): "
        "each re-places a few robots (the longest waiter or the last to arrive, and the robots in its way) "
        "and is kept only when neither the makespan nor the sum of arrivals grows and one shrinks; 0: none"))
    neighbourhood_size: int = field(default=6, metadata=param(
        "space_time: robots re-placed together in one neighbourhood round (the chosen robot included)"))
    neighbourhood_patience: int = field(default=16, metadata=param(
        "space_time: the neighbourhood search stops after this many rounds in a row that did not improve the "
        "plan; 0: only after neighbourhood_rounds"))
    one_by_one_rounds: int = field(default=1, metadata=param(
        "space_time: the fleet plan's last pass (fleet/one_by_one.py): up to this many placements per robot, each "
        "robot that arrives after its solo duration placed again alone against all the others' final motions, "
        "the latest first (quarter-orbit detour legs searched for one more than search_late late), kept only when "
        "neither the makespan nor the sum of arrivals grows and one shrinks; 0: none"))
    retime_sweeps: int = field(default=2, metadata=param(
        "space_time: once the plan is made, every slowed robot, the latest arrival first, is tuned again along its "
        "path against the others' final motions (fleet/steady_speeds.py) and kept when it arrives earlier, or as "
        "early with its speed held steadier (steady_window); another sweep follows one in which a robot arrived "
        "earlier, up to this many; 0: none"))
    steady_window: float = field(default=4.0, metadata=param(
        "space_time: a re-timed robot's speed (retime_sweeps, and a robot re-planned at run time) is read back "
        "steady, looking this far ahead: behind a slower robot it holds about that robot's speed instead of speeding "
        "up and braking in turn; 0: as fast as allowed at every sample", "s"))
    search_late: float = field(default=10.0, metadata=param(
        "space_time: a fleet that cannot be placed is placed again, with quarter-orbit detour legs searched for "
        "every robot whose best timing arrives more than this after the earliest it could (otherwise only for a "
        "robot with no timing at all; the last pass, one_by_one_rounds, searches them for a robot more than this "
        "late too), then also with robots keeping clear of the starts of robots placed after "
        "them that they would block, then with every robot keeping clear of the starts of all robots placed after it "
        "(revised prioritised planning); 0: no further attempts", "s"))
    lane_late: float = field(default=5.0, metadata=param(
        "space_time: a robot whose best timing arrives more than this after the earliest it could, where it meets "
        "or waits for another robot between walls (an obstacle or wall within three times 2 radius + clearance on "
        "either side), also tries lanes beside its own path (a distance plus 5 cm, and half that, to the right and "
        "the left, narrowed where walls come close), so that it passes a robot it meets head-on in an aisle instead "
        "of waiting for it; 0: none",
        "s"))
    step_aside: bool = field(default=True, metadata=param(
        "space_time: a fleet that no attempt places, where robots start at other robots' goals, is planned in two "
        "phases: those robots first step aside to the nearest free places, then every robot drives to its goal "
        "(fleet/step_aside.py), or with robots waiting in bays first; where those fail too, one robot at a time, in "
        "an order of moves found on a roadmap (one_at_a_time.py, at most 16 robots); false: exit 3 at once"))
    coordination_time_limit: float = field(default=120.0, metadata=param(
        "space_time: give up (exit 3) when coordinating the fleet takes longer than this wall time; 0: no limit",
        "s"))
    qo_max_cells: int = field(default=150000, metadata=param(
        "largest quarter-orbit decomposition tried first on big maps: the radius step is enlarged until the "
        "cells fit, then halved back towards qo_radius_step only when no path is found"))
    solo_workers: int = field(default=0, metadata=param(
        "worker processes (forked) that plan the robots' paths alone before coordination, for fleets of at "
        "least solo_workers_from robots: 1 plans them in this process, 0 uses os.cpu_count(); the same plan "
        "for any count"))
    solo_workers_from: int = field(default=16, metadata=param(
        "smallest fleet whose solo paths are planned by the solo_workers processes"))
    search_workers: int = field(default=0, metadata=param(
        "space_time: processes of the neighbourhood search (fleet/speculative.py): the next rounds run ahead in "
        "forked children as if the rounds before them fail, and are used only when they do; 1 runs every round "
        "in this process, 0 uses os.cpu_count(); the same plan for any count"))

    def __post_init__(self) -> None:
        check_choices(self)
        for name in ("pso_particles", "pso_max_iterations", "polygon_sides", "qo_refinements", "pso_patience",
                     "polynomial_degree", "qo_max_cells"):  # (first: a word or a bool is named as not an integer)
            if not isinstance(getattr(self, name), int) or isinstance(getattr(self, name), bool):
                raise ValueError(f"parameter {name!r} must be an integer, got {getattr(self, name)!r}")
        positive = ("qo_radius_step", "pso_particles", "pso_max_iterations", "pso_bound", "polygon_sides",
                    "margin", "ramp_time", "turn_rate", "delay_step", "polynomial_degree", "max_acceleration", "detour_offset",
                    "qo_max_cells")
        for name in positive:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) \
                    or value <= 0:
                raise ValueError(f"parameter {name!r} must be a number > 0, got {value!r}")
        for name in ("pso_inertia", "pso_c1", "pso_c2", "pso_tolerance", "pso_penalty", "max_delay", "detour_gain",
                     "coordination_time_limit", "turn_threshold", "max_wheel_acceleration", "search_late",
                     "steady_window"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value < 0:
                raise ValueError(f"parameter {name!r} must be a number >= 0, got {value!r}")
        # a yaw difference is at most pi, so a threshold above it switches the start turns off; beyond a full turn
        # it is taken for degrees, as a scenario's yaw is
        if self.turn_threshold > 2.0 * math.pi:
            raise ValueError(f"parameter 'turn_threshold' is {self.turn_threshold!r} rad, more than a full turn: "
                             f"degrees given for radians? (the default 0.5 rad is about 29 degrees; a value between "
                             f"pi and 2 pi switches the start turns off)")
        if not isinstance(self.order_rounds, int) or isinstance(self.order_rounds, bool) or self.order_rounds < 0:
            raise ValueError(f"parameter 'order_rounds' must be an integer >= 0, got {self.order_rounds!r}")
        for name, low in (("neighbourhood_rounds", 0), ("neighbourhood_size", 1), ("neighbourhood_patience", 0),
                          ("one_by_one_rounds", 0), ("retime_sweeps", 0)):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise ValueError(f"parameter {name!r} must be an integer >= {low}, got {value!r}")
        if self.max_reorders < 0 or not isinstance(self.max_reorders, int) or isinstance(self.max_reorders, bool):
            raise ValueError(f"parameter 'max_reorders' must be an integer >= 0, got {self.max_reorders!r}")
        for name in ("solo_workers", "solo_workers_from", "search_workers"):
            value = getattr(self, name)
            low = 2 if name == "solo_workers_from" else 0
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise ValueError(f"parameter {name!r} must be an integer >= {low}, got {value!r}")
        if self.qo_refinements < 0 or self.pso_patience < 1:
            raise ValueError("qo_refinements must be >= 0 and pso_patience >= 1")
        if self.polynomial_degree > MAX_POLYNOMIAL_DEGREE:  # (numpy's fit turns ill-conditioned and warns)
            raise ValueError(f"parameter 'polynomial_degree' must be at most {MAX_POLYNOMIAL_DEGREE}, got "
                             f"{self.polynomial_degree} (a fit of a higher degree is ill-conditioned)")
        if self.polygon_sides < 8:
            raise ValueError(f"polygon_sides must be >= 8, got {self.polygon_sides}")


@dataclass(frozen=True)
class PlannerNodeConfig(PlannerConfig):
    """Parameters of ``planner_node``: what to plan and where to report, plus every planner parameter."""

    scenario: str = field(default="", metadata=param("scenario YAML file to plan (required)"))
    seed: int = field(default=0, metadata=param(
        "random seed of PSO; same scenario and seed give the same plan (unless coordination_time_limit cuts a search "
        "short, which the plan's notes say)"))
    report_file: str = field(default="", metadata=param(
        "when non-empty, write the plan JSON (same layout as the plan command) to this file"))
    serve_goals: bool = field(default=True, metadata=param(
        "after the first plans, serve goals at run time (/<robot>/navigate_to_pose, /<robot>/goal_pose) and "
        "re-plan around stopped robots; false: plan once and idle"))

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.scenario, str) or not self.scenario.strip():
            raise ValueError("parameter 'scenario' is required: the path of a scenario YAML file")

    def planner_config(self) -> PlannerConfig:
        """The planner's own part of this configuration."""
        import dataclasses

        names = {f.name for f in dataclasses.fields(PlannerConfig)}
        return PlannerConfig(**{k: v for k, v in dataclasses.asdict(self).items() if k in names})
