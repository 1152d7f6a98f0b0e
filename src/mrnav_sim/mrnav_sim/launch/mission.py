"""One mission run of the launcher: start the graph, gate the start, watch progress, end, report."""
from __future__ import annotations

import json
import math
import os
import socket
import sys
import time
from pathlib import Path
from typing import Optional

import rclpy
from rclpy.context import Context
from std_srvs.srv import SetBool, Trigger

from mrnav_sim.ros import topics
from mrnav_sim.ros.domain import claim_domain_id, discovery_environment, domain_holder, pick_domain_id, record_holder, ros_environment
from mrnav_sim.ros.discovery_profile import discovery_profile, occupied_slots
from mrnav_sim.launch import exit_guard
from mrnav_sim.launch.graph_layout import PARTS, compose, select
from mrnav_sim.launch.graph_watch import absent_parts, foreign_publishers
from mrnav_sim.launch.metrics import add_goal_results, mission_metrics
from mrnav_sim.launch.output_dir import FAILURE_FIGURE, FAILURE_FILE
from mrnav_sim.launch.mission_summary import by_reason, summary_lines
from mrnav_sim.launch.mission_monitor import (STATE_NAMES, MissionMonitor, announced_robots, doubled_robots,
                                              other_interfaces, ready_ident)
from mrnav_sim.ros.interface_digest import interface_digest
from mrnav_sim.launch.progress_line import RobotProgress, progress_line, shown_state
from mrnav_sim.ros.node_main import make_executor
from mrnav_sim.launch.processes import NodeSpec, ProcessGroup
from mrnav_sim.model.scenario import Scenario
from mrnav_sim.model.yaml_file import dump_yaml
from mrnav_sim.sim.disturbances import active_keys

GOAL_REACHED = 4
FAULT = 5
READY_STATES = {1, 2, 3, 4}  # HOLDING, TRACKING, HOMING, GOAL_REACHED
MOVING_STATES = (2, 3)  # TRACKING, HOMING
BAG_TOPICS_WAIT = 5.0  # [s] longest wait, once the graph is ready, for the recorder to subscribe every documented topic
PROCESS_CHECK_PERIOD = 0.02  # [s] longest time between two looks at the node processes during the mission
PAUSED_PRINT_PERIOD = 5.0  # [s] between two progress lines on a log (not a terminal) while the simulation is paused
WAITING_REPEAT_S = 10.0  # [s] an unchanged waiting line is printed again after this long (the graph still waits)
LAST_RECORD_WAIT = 2.0  # [s] longest wait for the step record of the last robot's arrival
BAG_QUIET_S = 0.2  # [s] with simulated time paused at the end, the recorder has taken everything once quiet this long
BAG_DRAIN_S = 3.0  # [s] longest drain of the recorder at the end, before the nodes are stopped
BAG_DRAIN_SPLIT_S = 6.0  # [s] the same with nodes on another host: a lost last batch is sent again only after its
# writer's next periodic heartbeat (every 3 s, Fast DDS), since no later sample shows the gap
SIM_END_WAIT_S = 12.0  # [s] longest wait of a launcher without the simulator for the simulator's host to end
BAG_SETTLE_S = 60.0  # [s] longest wait, before the bag is closed, for the recorder to take what it has received
OBSERVERS_WAIT = 5.0  # [s] longest wait, in a split graph, for the other launchers to subscribe the step records
OBSERVERS_READY_WAIT = 30.0  # [s] longest wait, in a split graph, for the other launchers to say they have every plan
FOREIGN_WATCH_S = 1.0  # [s] shortest look for another graph's publishers on the domain before simulated time starts
FAULT_WATCH_S = 6.0  # [s] after a controller was seen in FAULT before the start: look this long for a foreign publisher
SPLIT_ALONE_HINT_S = 10.0  # [s] a split run's launcher that sees nothing of the other launchers' parts this long says so
PLAN_RESUBSCRIBE_S = 2.0  # [s] a launcher whose controllers are ready but that lacks plans this long subscribes them anew


def _members_text(members: tuple) -> list:
    """A container's node names for a progress line: the controllers as one item beyond three of them."""
    controllers = [m for m in members if m.startswith("controller_")]
    rest = [m for m in members if not m.startswith("controller_")]
    return rest + (controllers if len(controllers) <= 3 else [f"{len(controllers)} controllers"])


class Mission:
    """The launcher's run: see :mod:`mrnav_sim.bringup` for the user-facing description."""

    def __init__(self, scenario: Scenario, scenario_path: Path, out: Path, config: Path, args, stop,
                 tasks: Optional[list] = None) -> None:
        self.scenario = scenario
        self.tasks = tasks  # a task list (--tasks): the scenario's goals are its starts; None: the scenario's mission
        self.task_runner = None
        self.scenario_path = scenario_path
        self.out = out
        self.config = config
        self.args = args
        self.stop = stop
        self.failures: dict[str, str] = {}
        self.notes: list[str] = []
        self.output_closed = False  # the launcher's standard output was closed by its reader (see _say)
        self.t_start_wall: Optional[float] = None
        self.paused_wall = 0.0  # [s] of wall time after the start with simulated time paused (pause_at, a re-plan)
        self._pause_seen: Optional[float] = None  # time.monotonic() the progress line first saw the current pause
        self.t_end_wall: Optional[float] = None
        self.started_sim = False
        self.sim_time_end: Optional[float] = None  # simulated time when the mission ended (before --hold)
        self._plan_report: dict = {}
        self._scored: Optional[Scenario] = None  # the goals the results measure the robots against (see _report)
        self._goal_results: dict = {}  # robot -> how its last goal served ended (--serve; see _report)
        self.recorder = None  # BagRecorder, unless --no-bag
        self.recorder_thread = None  # its RecorderThread (its own executor), with it
        self.refused: Optional[str] = None  # why the run was refused (exit 2)

    # ------------------------------------------------------------------ graph
    def _params_file(self, name: str) -> list[str]:
        path = self.config / name
        return ["--params-file", str(path)] if path.exists() else []

    def _controller_choice(self) -> tuple:
        """(the controllers' name, their model file or None: the shipped one): ``--controller`` and ``--model``, else
        controller.yaml's."""
        import yaml

        try:
            params = yaml.safe_load((self.config / "controller.yaml").read_text())["/**"]["ros__parameters"]
        except (OSError, yaml.YAMLError, KeyError, TypeError):
            params = {}
        model = self.args.model or params.get("model_file") or None
        model = None if model is None else str(Path(model).resolve())
        return self.args.controller or params.get("controller") or "mernn", model

    def _model_problem(self) -> Optional[str]:
        """Why the MERNN controllers will refuse their model for this scenario's robot and sample time (the check each
        controller makes at its start, made here before the plan), or None (another controller, a usable model, or
        no mrnav_controller installed here to check with)."""
        name, model = self._controller_choice()
        if name != "mernn":
            return None
        try:
            from mrnav_controller.network.model_file import ModelError, load_model
        except ImportError:
            return None
        try:
            load_model(model, self.scenario.robot, self.scenario.sample_time)
        except ModelError as exc:
            return str(exc)
        return None

    def _controller_used(self) -> dict:
        """``metrics.json``'s ``controller``: the controllers' ``name`` (``--controller``, else controller.yaml's),
        their ``model_file`` (``--model``, else controller.yaml's; null: the shipped model) and its ``model_sha256``
        (the shipped model's too with the MERNN; null without a model, or when it cannot be read)."""
        import hashlib

        name, model = self._controller_choice()
        read = model
        if read is None and name == "mernn":  # the shipped model's digest: which one it was, revision to revision
            try:
                from mrnav_controller.network.model_file import default_model_path

                read = str(default_model_path())
            except (ImportError, OSError):
                read = None
        try:
            digest = hashlib.sha256(Path(read).read_bytes()).hexdigest() if read else None
        except OSError:
            digest = None
        return {"name": name, "model_file": model, "model_sha256": digest}

    def _node_specs(self) -> list[NodeSpec]:
        sc = str(self.scenario_path)
        mode = "realtime" if self.args.realtime else "lockstep"
        specs = [
            NodeSpec("planner", "mrnav_planner.planner_node",
                     [*self._params_file("planner.yaml"), "-p", f"scenario:={sc}", "-p",
                      f"report_file:={self.out.resolve() / 'plan.json'}", "-p", f"seed:={self.args.seed}",
                      "-p", "use_sim_time:=true",
                      # --hold parks the robots: no goals served (the results stay the mission's); --serve serves
                      # them, and a task list's mission sends its own
                      *(["-p", "serve_goals:=false"] if self.args.hold and not getattr(self.args, "serve", False)
                        and getattr(self.args, "tasks", None) is None else [])]),
            NodeSpec("sim", "mrnav_sim.sim.sim_node",
                     [*self._params_file("sim.yaml"), "-p", f"scenario:={sc}", "-p", "autostart:=false",
                      "-p", f"mode:={mode}",
                      *(["-p", f"pause_at:={self.args.pause_at}"] if self.args.pause_at else []),
                      # serving goals in lockstep: a parked fleet steps at the realtime pace (see SimConfig)
                      *(["-p", "parked_realtime:=true"] if getattr(self.args, "serve", False) else [])]),
        ]
        overrides = []
        if self.args.controller:
            overrides += ["-p", f"controller:={self.args.controller}"]
        if self.args.model:
            overrides += ["-p", f"model_file:={self.args.model}"]
        for name in self.scenario.robot_names:
            specs.append(NodeSpec(f"controller_{name}", "mrnav_controller.controller_node",
                                  [*self._params_file("controller.yaml"), "-r", f"__ns:=/{name}",
                                   "-p", f"robot_name:={name}", "-p", f"scenario:={sc}", "-p", "use_sim_time:=true",
                                   *overrides], robot=name, critical=False))
        return specs

    def _process_specs(self) -> list[NodeSpec]:
        """The processes this launcher starts: its parts of the graph (``--only``, ``--robots``), composed."""
        specs = select(self._node_specs(), getattr(self.args, "only", PARTS), getattr(self.args, "robots", None))
        return compose(specs, getattr(self.args, "compose", "none"), self.out / "logs")

    @property
    def runs_sim(self) -> bool:
        """True when the simulator is started here: this launcher then gates the start of simulated time."""
        return "sim" in getattr(self.args, "only", PARTS)

    def _say(self, text: str) -> None:
        """Print a line of the launcher's output. Where its reader went away (``bringup ... | head -1``) the run goes
        on with its output discarded (the Python docs' way for SIGPIPE): the results are in the run folder."""
        try:
            print(text, flush=True)
        except BrokenPipeError:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # (what is still buffered for the closed pipe goes there too)
            os.close(devnull)
            if not self.output_closed:
                self.output_closed = True
                self.notes.append("the launcher's standard output was closed by its reader; the rest of it was dropped")

    # ------------------------------------------------------------------ run
    def run(self) -> int:
        if self.args.domain_id is not None:
            domain = self.args.domain_id
            holder = domain_holder(domain)
            handed_down = holder is not None and holder.get("pid") == os.getppid()  # a test or tool holding it for us
            split = self._split()  # shares the domain with its peers
            if not handed_down and not claim_domain_id(domain, shared=split):
                who = (f"pid {holder.get('pid', '?')}, output {holder.get('out') or '(none given)'}" if holder
                       else "a process that did not say which")
                print(f"bringup: ROS_DOMAIN_ID={domain} is held by another mrnav run on this machine ({who}); "
                      f"choose another --domain-id or leave it out to get a free one", file=sys.stderr)
                return 2
        else:
            try:
                domain = pick_domain_id()
            except ValueError as exc:  # a malformed MRNAV_DOMAIN_IDS
                print(f"bringup: {exc}", file=sys.stderr)
                return 2
        self.domain = domain
        record_holder(domain, out=str(self.out.resolve()))
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "logs").mkdir(exist_ok=True)
        # The launcher's own participant (the observer) discovers as its children do.
        os.environ.update(discovery_environment(getattr(self.args, "discovery", None)))
        env = ros_environment(domain)
        # every process's ROS 2 log files (rcl's python_<pid>_<time>.log) in the run folder, not ~/.ros/log, unless
        # the user chose a place
        env.setdefault("ROS_LOG_DIR", str((self.out / "logs" / "ros").resolve()))
        if getattr(self.args, "only", PARTS) != PARTS:  # a split graph: batch the per-step messages between hosts
            env.setdefault("MRNAV_STEP_BRIDGE", "1")
        n = len(self.scenario.robots)
        exported = os.environ.get("ROS_DOMAIN_ID", "").strip()
        unused = (f" (not the exported ROS_DOMAIN_ID={exported}: each run picks a free one, --domain-id {exported} "
                  f"takes that)") if self.args.domain_id is None and exported and exported != str(domain) else ""
        self._say(f"mrnav: scenario '{self.scenario.name}' ({n} robot{'s' if n != 1 else ''}), "
                  f"ROS_DOMAIN_ID={domain}{unused}, output {self.out}")
        only = getattr(self.args, "only", PARTS)
        if only != PARTS or getattr(self.args, "robots", None) or env["ROS_AUTOMATIC_DISCOVERY_RANGE"] != "LOCALHOST":
            here = ", ".join(only) + (f" (robots {', '.join(self.args.robots)})" if self.args.robots else "")
            peers = env.get("ROS_STATIC_PEERS", "")
            self._say(f"mrnav: this host runs {here}; discovery {env['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
                      + (f", static peers {peers}" if peers else ""))
        problem = self._model_problem() if "controllers" in only else None
        if problem:  # said before the plan is made, not only once the controllers start after it
            self._say(f"mrnav: warning: the controllers will refuse their model (controller FAULT before the start, "
                      f"exit 1): {problem}")
        specs = self._process_specs()
        # LOCALHOST discovery reaches 32 participant slots only: list every slot this run needs (see discovery_profile).
        updates, notes = discovery_profile(domain, 1 + len(specs), occupied_slots(domain), env, Path.cwd(),
                                           self.out / "logs" / "fastdds_discovery.xml")
        env.update(updates)
        os.environ.update(updates)  # the launcher's own participant (created below) too
        for line in notes:
            self._say(line)
        procs = ProcessGroup(env, self.out / "logs")
        context = Context()
        own = "ROS_LOG_DIR" not in os.environ  # (the launcher's own log file too: rcl reads it at its first init)
        if own:
            os.environ["ROS_LOG_DIR"] = env["ROS_LOG_DIR"]
        try:
            rclpy.init(context=context, domain_id=domain, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        finally:
            if own:
                del os.environ["ROS_LOG_DIR"]
        # A split graph's launcher without a bag takes the step records in batches (one wake-up per status instead
        # of per step, on cores the lockstep round trip shares); with the bag its recorder takes each anyway.
        # MRNAV_STEP_RECORDS=each: one by one as on one host (to compare).
        batched = only != PARTS and self.args.no_bag and os.environ.get("MRNAV_STEP_RECORDS", "batched") != "each"
        monitor = MissionMonitor(self.scenario, context=context, batched_steps=batched,
                                 goal_results=bool(getattr(self.args, "serve", False)))
        executor = make_executor(context)
        executor.add_node(monitor)
        if self.tasks:
            from mrnav_sim.launch.task_list import Schedule
            from mrnav_sim.launch.task_runner import TaskRunner

            self.task_runner = TaskRunner(monitor, Schedule(self.tasks), self._say)
        if not self.args.no_bag:
            self._open_bag(context, executor)
        t0 = time.monotonic()
        code = 1
        try:
            for spec in specs:
                procs.start(spec)
            procs.write_manifest(self.out / "nodes.json")
            ok = self._wait_ready(monitor, executor, procs, t0)
            if ok:
                self._run_mission(monitor, executor, procs, t0)
            if (self.args.hold or getattr(self.args, "serve", False)) and not self.stop.requested:
                self._hold(monitor, executor, procs)
        finally:
            self.t_end_wall = self.t_end_wall or time.monotonic()
            if "sim" in only and not self.stop.requested:
                self._drain_into_bag(monitor, executor)
            elif only != PARTS and not self.stop.requested:
                self._wait_for_simulator_end(monitor, executor)
            # A container stops all its nodes in turn: give it time in proportion (about 0.1 s per node).
            exits = procs.stop_all(grace=5.0 + 0.1 * max((len(p.spec.robots) for p in procs.procs), default=0))
            # Drain what is still queued for the observer.
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.02)
            if getattr(self.args, "serve", False):
                self.sim_time_end = monitor.sim_time  # --serve: the results cover the goals served after the mission
            if self.stop.requested and not self.args.hold:
                # Interrupted: the results cover every step the simulator ran, including the records that were
                # still queued for the observer when the signal came (nothing lost).
                self.sim_time_end = max(self.sim_time_end or 0.0, monitor.sim_time)
            code = self._report(monitor, procs, exits)
            # The results are written: the teardown below runs in the middleware, where nothing else bounds it.
            exit_guard.arm()
            executor.shutdown(timeout_sec=1.0)
            if self.recorder is not None:
                self.recorder_thread.stop()  # (stopped already when the bag was closed)
                self.recorder.node.destroy_node()
            monitor.destroy_node()
            if context.ok():
                rclpy.shutdown(context=context)
            context.destroy()  # the DDS participant, here under the guard (else in the interpreter's finalization)
            exit_guard.disarm()
        return 2 if self.refused else code

    def _drain_into_bag(self, monitor: MissionMonitor, executor) -> None:
        """Before the nodes are stopped: pause simulated time and take what is still on its way to the recorder.

        Each topic is its own reliable stream: a step's record can arrive before the odometry sent ahead of it on
        another topic, and a process that ends drops what it has not delivered yet (one odometry sample was seen
        missing from a bag). Paused, nothing new is sent; the recorder is drained until it has taken nothing for
        ``BAG_QUIET_S`` and every robot's recorded odometry has its controller's answers (a command and a tracking
        error each, unless its controller failed: from another host they can come later than a quiet spell; one was
        seen missing from a split graph's bag), at most ``BAG_DRAIN_S``. Called by the launcher that runs the simulator, unless interrupted.
        """
        if self.recorder is None:
            return
        self._call(monitor.pause_client, Trigger.Request(), executor, 2.0)
        self.recorder_thread.discover_now()  # topics that appeared since its last look (a mission shorter than its period)
        end = time.monotonic() + (BAG_DRAIN_SPLIT_S if getattr(self.args, "only", PARTS) != PARTS else BAG_DRAIN_S)
        while time.monotonic() < end and (time.monotonic() - self.recorder.last_message < BAG_QUIET_S
                                          or self.recorder.unanswered(self.failures)):
            executor.spin_once(timeout_sec=0.02)

    def _wait_for_simulator_end(self, monitor: MissionMonitor, executor) -> None:
        """A split graph's launcher without the simulator: keep this host's nodes until the simulator's host has
        drained its bag and stopped the simulator (no publisher of ``/mrnav/sim_status`` left), at most
        ``SIM_END_WAIT_S``. What this host's nodes sent last (the controllers' last commands, their statuses) is
        repaired from their writers if a datagram to the other host's recorder was lost; a process that ends takes
        that with it (a bag of the simulator's host once lacked the last step's command)."""
        end = time.monotonic() + SIM_END_WAIT_S
        while time.monotonic() < end and monitor.count_publishers(topics.SIM_STATUS) > 0:
            executor.spin_once(timeout_sec=0.02)

    def _open_bag(self, context, executor) -> None:
        """Start recording every topic into ``<out>/bag`` (rosbag2, MCAP); the containers' per-robot step topics from
        their batches unless ``MRNAV_BAG_BATCHES=0`` (see :mod:`mrnav_sim.record.bag_recorder`)."""
        from mrnav_sim.record.bag_file import BagWriter
        from mrnav_sim.record.bag_recorder import BagRecorder
        from mrnav_sim.record.recorder_thread import RecorderThread

        node = rclpy.create_node("mrnav_recorder", context=context, start_parameter_services=False)
        self.recorder = BagRecorder(node, BagWriter(self.out / "bag"),
                                    batches=os.environ.get("MRNAV_BAG_BATCHES", "1") != "0")
        # its own executor and thread: the monitor's messages never wait behind the recorder's backlog
        self.recorder_thread = RecorderThread(self.recorder, context, period=0.2)

    def _refuse(self, problems: list[str]) -> None:
        self.refused = (f"another ROS graph runs on ROS_DOMAIN_ID={self.domain}: " + "; ".join(problems)
                        + "; its messages would be taken for this run's. Stop it or choose another --domain-id")
        self.failures["mission"] = self.refused
        print(f"bringup: {self.refused}", file=sys.stderr)

    def _foreign_publishers(self, node, procs: ProcessGroup) -> list[str]:
        """:func:`.graph_watch.foreign_publishers` of this run (none in a graph split over hosts: there the other
        hosts' publishers belong to this run); the launcher's own process counts as one of the run's."""
        if tuple(getattr(self.args, "only", PARTS)) != tuple(PARTS):
            return []
        return foreign_publishers(node, self.scenario.robot_names, [p.pid for p in procs.procs] + [os.getpid()])

    def _check_processes(self, procs: ProcessGroup, monitor: MissionMonitor) -> bool:
        """Record dead nodes; return False when a critical node died (the mission cannot go on)."""
        alive = True
        for p in procs.newly_dead():
            why = p.describe_exit()
            if p.popen.returncode == 0:  # a node exits 0 after SIGTERM or SIGINT: not a crash, but it stopped mid-way
                why += " (a clean exit: stopped by a signal such as SIGTERM while the graph ran)"
            when = f"t = {monitor.sim_time:.1f} s"
            if p.spec.robots and not p.spec.critical:
                for robot in p.spec.robots:
                    self.failures.setdefault(robot, f"its controller's process {p.spec.name} {why} at {when}")
                self._say(f"mrnav: the process {p.spec.name} with the controllers of {', '.join(p.spec.robots)} "
                          f"{why} at {when}; the others go on")
            elif p.spec.robot:
                self.failures.setdefault(p.spec.robot, f"its controller {why} at {when}")
                self._say(f"mrnav: controller of {p.spec.robot} {why} at {when}; the others go on")
            else:
                own = f"node {p.spec.name} {why} at {when}"
                fresh = p.spec.name not in self.failures
                self.failures.setdefault(p.spec.name, own)
                # a container is named as one ("node graph exited" read as the whole node graph gone)
                what = (f"the process {p.spec.name} (nodes {', '.join(_members_text(p.spec.members))})"
                        if p.spec.members else f"node {p.spec.name}")
                self._say(f"mrnav: {what} {why} at {when}; ending the mission")
                if p.spec.runs("planner"):
                    lines = p.log_path.read_text(errors="replace").strip().splitlines()
                    if p.spec.members:  # a container: only the planner's own lines
                        lines = [ln for ln in lines if "[planner_node]" in ln or ln.startswith("  - ")]
                    errors = [ln.split("]: ", 1)[-1] for ln in lines if "[ERROR]" in ln or ln.startswith("  - ")]
                    for line in (errors or lines[-6:]):
                        self._say(f"  planner: {line}")
                    if errors:
                        inside = f" (in the process {p.spec.name})" if p.spec.name != "planner" else ""
                        self.failures.setdefault("planner", f"node planner{inside} {why} at {when}")
                        self.failures["planner"] += ": " + " ".join(e.strip() for e in errors)
                        if inside and fresh and self.failures.get(p.spec.name) == own:
                            del self.failures[p.spec.name]  # the container's exit is the planner's: said once
                alive = False
        return alive

    def _split(self) -> bool:
        """Whether this launcher starts only a part of the graph (``--only``, ``--robots``): the rest runs elsewhere."""
        return tuple(getattr(self.args, "only", PARTS)) != tuple(PARTS) or bool(getattr(self.args, "robots", None))

    def _own_robots(self) -> list[str]:
        """The robots whose controllers this launcher runs (``--only``, ``--robots``)."""
        if "controllers" not in getattr(self.args, "only", PARTS):
            return []
        return list(getattr(self.args, "robots", None) or self.scenario.robot_names)

    def _wait_ready(self, monitor: MissionMonitor, executor, procs: ProcessGroup, t0: float) -> bool:
        names = self.scenario.robot_names
        last_print, last_line = 0.0, ""
        last_discover = 0.0
        ready_since: Optional[float] = None
        expected = set(topics.graph_topics(names))
        plans_missing_since: Optional[float] = None
        split = self._split()
        hinted = False  # (a split run: told once that nothing of the other launchers' parts is seen)
        said_launchers = False  # (a split run: told once that the other launchers' word is waited for)
        fault_since: Optional[float] = None  # when a controller was first seen in FAULT
        planned, ready = [], []
        while not self.stop.requested:
            executor.spin_once(timeout_sec=0.02)
            if time.monotonic() - last_discover > 0.2:
                last_discover = time.monotonic()  # (the recorder looks for new topics on its own thread)
                foreign = self._foreign_publishers(monitor, procs)
                if foreign:
                    self._refuse(foreign)
                    return False
            if not self._check_processes(procs, monitor):
                return False
            planned = [n for n in names if n in monitor.plans]
            ready = [n for n in names if monitor.state_of(n) in READY_STATES]
            faults = [n for n in names if monitor.state_of(n) == FAULT]
            for n in faults:
                self.failures.setdefault(n, f"controller FAULT before the start: {monitor.status[n].message}")
            if faults and self._foreign_publishers(monitor, procs):
                continue  # another graph's messages may have caused it: refused at the next check
            if faults:
                fault_since = fault_since or time.monotonic()
            if fault_since is not None and time.monotonic() - fault_since < FAULT_WATCH_S:
                # A controller can get another graph's message (a latched plan) before this launcher has discovered
                # its publisher (over 1.8 s once, on a loaded machine), and recover when this run's plan replaces
                # it: a fault, even one since cleared, holds the start until that publisher is seen (refused,
                # exit 2) or FAULT_WATCH_S has passed (a fault of this run's own: reported, exit 1).
                continue
            if faults:
                # (named, the robots with one reason together: the fleet's one message twice, unnamed, on one line)
                self._say(f"mrnav: controller fault: {'; '.join(by_reason({n: self.failures[n] for n in faults}))}")
                return False
            if split and not self.runs_sim and len(ready) == len(names) and len(planned) < len(names):
                # The controllers have their plans but this launcher's participant has not been given them (seen in
                # about 4 % of split runs on a loaded machine: a DDS match missed in one direction): a new reader
                # is matched anew and gets the latched plan.
                plans_missing_since = plans_missing_since or time.monotonic()
                if time.monotonic() - plans_missing_since > PLAN_RESUBSCRIBE_S:
                    missing = [n for n in names if n not in monitor.plans]
                    monitor.resubscribe_plans(missing)
                    self.notes.append(f"plans of {', '.join(missing)} not received while the controllers were ready: "
                                      f"subscribed anew after {time.monotonic() - plans_missing_since:.1f} s")
                    plans_missing_since = time.monotonic()
            if len(planned) == len(names) and len(ready) == len(names):
                ready_since = ready_since or time.monotonic()
                if self.recorder is not None and not expected <= self.recorder.topics:
                    if time.monotonic() - ready_since < BAG_TOPICS_WAIT:
                        continue  # (the periodic check above still looks for foreign publishers meanwhile)
                    missing = sorted(expected - self.recorder.topics)
                    self.notes.append(f"bag: not recorded (no publisher seen before the start): {', '.join(missing)}")
                    expected = set()
                if time.monotonic() - t0 < FOREIGN_WATCH_S:
                    # Discovery of the participants already on the domain takes a while (longer on a loaded machine):
                    # a graph ready sooner than this still gives another graph's publishers time to be seen.
                    continue
                # Once more right before the start (a scan of every topic's publishers: not after every message).
                foreign = self._foreign_publishers(monitor, procs)
                if foreign:
                    self._refuse(foreign)
                    return False
                if split or not self.runs_sim:  # a launcher of a split graph says it is ready, with its interfaces
                    own = ready_ident(f"{socket.gethostname()}:{os.getpid()}", self._own_robots())
                    monitor.announce_ready(own)
                    others = other_interfaces(monitor.ready_launchers, interface_digest())
                    doubled = doubled_robots(monitor.ready_launchers, own)
                    if others:  # their messages and ours would never match: the graph would stand still, silent
                        self.failures["mission"] = (
                            f"the launcher(s) {', '.join(others)} run other mrnav_msgs interfaces than this one "
                            f"(interfaces {interface_digest()}): their messages never match; run the same mrnav "
                            f"version (make setup after updating) on every host")
                    elif doubled:  # both would command the robot; one's commands would be dropped unsaid
                        self.failures["mission"] = "two launchers run the controller of " + "; ".join(
                            f"{robot} ({', '.join(whos)})" for robot, whos in doubled.items()) + \
                            ": give each robot's controller to one launcher (--only controllers --robots NAME,...)"
                    if others or doubled:
                        self._say(f"mrnav: {self.failures['mission']}")
                        return False
                if not self.runs_sim:  # the simulator runs on another host; its launcher starts the time
                    if monitor.sim_status is not None and monitor.sim_status.running:
                        self.t_start_wall = time.monotonic()
                        self.started_sim = True
                        self._say(f"mrnav: all {len(names)} plans received and controllers ready; simulated "
                                  f"time started by the simulator's host after {time.monotonic() - t0:.1f} s")
                        return True
                elif (split and monitor.unmatched_observers()
                      and time.monotonic() - ready_since < OBSERVERS_WAIT):
                    # A split graph: the other hosts' launchers see the mission only through the volatile step
                    # records and simulator status; started before they subscribe, a short mission could be over
                    # before they do, and they would wait for a start they never see.
                    continue
                elif (split and (len(monitor.ready_launchers) < monitor.launchers() - 1
                                 or not set(names) <= set(self._own_robots()) | announced_robots(monitor.ready_launchers))
                      and time.monotonic() - ready_since < OBSERVERS_READY_WAIT):
                    # ... and each of them says (latched) when it has every plan: seeing its readers subscribed does
                    # not mean it has matched the planner's writers (discovery goes each way on its own). Until the
                    # launchers that say so run every robot's controllers: their controllers can be seen ready before
                    # the launcher itself is (then counted as none), and that launcher would never see the mission
                    if not said_launchers and not self.args.quiet:  # (the waiting line above says 0/N, long stale)
                        said_launchers = True
                        unseen = sorted(set(names) - set(self._own_robots()) - announced_robots(monitor.ready_launchers))
                        self._say(f"mrnav: every plan received and controllers ready; waiting up to "
                                  f"{OBSERVERS_READY_WAIT:.0f} s for the launcher(s) of "
                                  f"{', '.join(unseen) if unseen else 'the other hosts'} to say so too (with controllers no "
                                  f"launcher started, the mission starts once that wait is over)")
                    continue
                elif self._call(monitor.start_client, Trigger.Request(), executor, 2.0):
                    self.t_start_wall = time.monotonic()
                    self.started_sim = True
                    plans = "the plan" if len(names) == 1 else f"all {len(names)} plans"
                    self._say(f"mrnav: {plans} received and controllers ready after "
                              f"{time.monotonic() - t0:.1f} s; simulated time started")
                    return True
            now = time.monotonic()
            if now - t0 > self.args.timeout:
                self.failures["mission"] = (f"not ready after {self.args.timeout:.0f} s: plans {len(planned)}/"
                                            f"{len(names)}, controllers ready {len(ready)}/{len(names)}")
                self._say(f"mrnav: {self.failures['mission']}")
                return False
            planning = len(planned) < len(names) and monitor.planner_progress
            if now - last_print > (1.0 if planning else 2.0) and not self.args.quiet:
                extra = f" (planner: {monitor.planner_progress})" if planning else ""
                line = (f"mrnav: waiting: plans received {len(planned)}/{len(names)}{extra}, controllers ready "
                        f"{len(ready)}/{len(names)}")
                if line != last_line or now - last_print > WAITING_REPEAT_S:  # the same line again only now and then
                    self._say(line)
                    last_print, last_line = now, line
            if split and not hinted and now - t0 > SPLIT_ALONE_HINT_S:
                absent = absent_parts(monitor, self.scenario.robot_names, getattr(self.args, "only", PARTS))
                if absent:
                    hinted = True
                    self._say(f"mrnav: after {SPLIT_ALONE_HINT_S:.0f} s no {' and no '.join(absent)} of this run is seen on "
                              f"ROS_DOMAIN_ID={self.domain} (discovery {os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}):"
                              f" is its launcher running, with this --domain-id and a discovery that reaches this host?")
        # interrupted (SIGINT, SIGTERM) before simulated time started
        self.failures["mission"] = (f"interrupted (SIGINT/SIGTERM) before the start: plans {len(planned)}/{len(names)}, "
                                    f"controllers ready {len(ready)}/{len(names)}")
        return False

    def _call(self, client, request, executor, timeout: float):
        if not client.service_is_ready():
            return None
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        if not future.done():
            return None
        result = future.result()
        return result if getattr(result, "success", False) else None

    def _robot_state(self, monitor: MissionMonitor, name: str, dead: set[str]) -> str:
        """'done' (goal reached or fault), 'orphan' (its controller died and no other speaks for it) or 'active'.

        ``dead``: the robots whose controller's process has ended (computed once per check, not per robot).
        """
        if monitor.state_of(name) in (GOAL_REACHED, FAULT):
            return "done"
        if name in dead and time.monotonic() - monitor.status_wall.get(name, 0.0) > 3.0:
            return "orphan"
        return "active"

    def _run_mission(self, monitor: MissionMonitor, executor, procs: ProcessGroup, t0: float) -> None:
        names = self.scenario.robot_names
        last_print = time.monotonic()
        orphaned_since: Optional[float] = None
        tty = sys.stdout.isatty()
        last_check, seen = -math.inf, None
        paused_since: Optional[float] = None
        if self.recorder_thread is not None:
            self.recorder_thread.period = 0.5  # topics that appear during the mission are recorded too
        while not self.stop.requested:
            executor.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            # The robots' states change only with a controller_status message or a process exit: look again on a
            # new status, else every PROCESS_CHECK_PERIOD (the recorder takes hundreds of messages per step with
            # 100 robots, and an O(N) scan after each of them cost the launcher more than recording them).
            if monitor.status_count == seen and now - last_check < PROCESS_CHECK_PERIOD:
                continue
            seen, last_check = monitor.status_count, now
            paused_since = self._count_pause(monitor, paused_since, now)
            if not self._check_processes(procs, monitor):
                break
            dead = self._dead_robots(procs)
            states = [self._robot_state(monitor, n, dead) for n in names]
            if self.task_runner is not None:
                # A task list: the mission ends when every task is done (reached, refused or aborted).
                self.task_runner.poll(monitor.sim_time)
                if self.task_runner.schedule.done:
                    break
            elif "active" not in states:
                # Robots whose controller died get --grace seconds for a replacement controller to take over.
                if "orphan" not in states:
                    break
                if orphaned_since is None:
                    orphaned_since = time.monotonic()
                    # the grace is wall time: in lockstep, 20 to 50 times faster, it ran a hundred seconds of parked
                    # robots into the results; in realtime it is as many seconds simulated as waited
                    if not self.args.realtime and self.runs_sim:
                        monitor.realtime_client.call_async(SetBool.Request(data=True))
                if time.monotonic() - orphaned_since > self.args.grace:
                    break
            else:
                if orphaned_since is not None and not self.args.realtime and self.runs_sim:
                    monitor.realtime_client.call_async(SetBool.Request(data=False))  # a controller took over
                orphaned_since = None
            now = time.monotonic()
            if now - t0 > self.args.timeout:
                self.failures["mission"] = f"timeout: {self.args.timeout:.0f} s of wall-clock time"
                self._say(f"mrnav: {self.failures['mission']}")
                break
            # twice a second; while paused (nothing changes but the wall clock) every PAUSED_PRINT_PERIOD on a log
            period = PAUSED_PRINT_PERIOD if not tty and self._paused(monitor) else 0.5
            if now - last_print >= period and not self.args.quiet:
                last_print = now
                line = self._progress_line(monitor, dead)
                self._say(line) if not tty else print("\r" + line, end="", flush=True)
        if self.stop.requested and "mission" not in self.failures:
            self.failures["mission"] = "interrupted (SIGINT/SIGTERM) before every robot reached its goal"
        self.t_end_wall = time.monotonic()
        if paused_since is not None:
            self.paused_wall += self.t_end_wall - paused_since
        self.sim_time_end = monitor.sim_time
        if len(monitor.goal_time) == len(names) and not self.failures and not self.args.realtime:
            # Lockstep: the mission ends at the step the last robot arrived (its command there is zero, so the
            # robots stand still from then on): wait for that step's record, so that every run logs the same rows
            # whatever the timing of the messages. (In realtime a robot still moves on the latest command until
            # its zero command arrives: there the log runs on to the end.)
            # The GOAL_REACHED status the launcher got may be a later one (the latched status keeps only the last):
            # the arrival is read from the step records instead, which hold every step: after its last non-zero
            # command a robot stands still, so the run ends one step after the last robot's last moving command.
            # A task list's mission ends when its last task does, also a refusal or an abort after the last
            # arrival (the robots stood still meanwhile; the tasks' figures are measured up to it).
            tasks_end = self.task_runner.schedule.last_end_s if self.task_runner is not None else None
            end = max([*monitor.goal_time.values()] + ([tasks_end] if tasks_end is not None else []))
            deadline = time.monotonic() + LAST_RECORD_WAIT
            while monitor.logged_until < end - 1e-9 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            last = max(monitor.last_moving_step(n) for n in names) + 1
            self.sim_time_end = min(max(last * self.scenario.sample_time, tasks_end or 0.0), monitor.logged_until)
        if not self.args.quiet:  # the state it ended in, not the last half second's, at the time the results say
            line = self._progress_line(monitor, self._dead_robots(procs), self.sim_time_end, self.t_end_wall)
            self._say(line) if not tty else print("\r" + line, flush=True)
        for n in names:
            if monitor.state_of(n) == FAULT:
                self.failures.setdefault(n, f"controller FAULT: {monitor.status[n].message}")

    @staticmethod
    def _dead_robots(procs: ProcessGroup) -> set:
        """The robots whose controller's process has ended."""
        return {r for p in procs.procs if p.returncode() is not None
                for r in (p.spec.robots or ((p.spec.robot,) if p.spec.robot else ()))}

    def _progress_line(self, monitor: MissionMonitor, dead: set = frozenset(), sim_time: Optional[float] = None,
                       wall_now: Optional[float] = None) -> str:
        """The progress line; ``dead``: robots whose controller's process has ended (their last status is stale);
        ``sim_time`` [s] and ``wall_now`` (a time.monotonic() reading) in place of the latest (the mission's end)."""
        now = time.monotonic() if wall_now is None else wall_now
        wall = now - (self.t_start_wall or now)
        sim_time = monitor.sim_time if sim_time is None else sim_time
        robots = []
        served = monitor.served_results()  # a robot held where a canceled or aborted goal stopped it is not at a goal
        for n in self.scenario.robot_names:
            msg = monitor.status.get(n)
            if n in dead and time.monotonic() - monitor.status_wall.get(n, 0.0) > 3.0:  # (no other controller speaks)
                robots.append(RobotProgress(n, None, monitor.distance_to_goal(n, monitor.plan_end(n)),
                                            "controller gone"))
                continue
            # the distance to where the robot's latest plan ends: its scenario goal, a task's, a goal served
            state = shown_state(STATE_NAMES.get(msg.state, "?"), monitor.status_stamp(n), monitor.plan_received(n),
                                served.get(n)) if msg else "no status"
            robots.append(RobotProgress(n, monitor.progress(n), monitor.distance_to_goal(n, monitor.plan_end(n)), state))
        paused = self._paused(monitor)
        if not paused:
            self._pause_seen = None
        elif self._pause_seen is None:
            self._pause_seen = now
        return progress_line(sim_time, sim_time / wall if wall > 0 else 0.0, robots, paused,
                             now - (self._pause_seen or now))

    def _shell_env(self) -> str:
        """What another shell exports to see this graph: its domain and, since a participant with the default
        discovery range (SUBNET) does not find one kept to LOCALHOST (the ros2 CLI listed none of its topics),
        its discovery range."""
        return (f"ROS_DOMAIN_ID={self.domain} "
                f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') or 'SUBNET'}")

    def _count_pause(self, monitor: MissionMonitor, since: Optional[float], now: float) -> Optional[float]:
        """Add a pause that ended to :attr:`paused_wall`; the wall time [s] a pause still going on began, or None."""
        if self._paused(monitor):
            return now if since is None else since
        if since is not None:
            self.paused_wall += now - since
        return None

    def _paused(self, monitor: MissionMonitor) -> bool:
        """Simulated time stands still after the start (a pause_at pause, a pause for a re-plan)."""
        return self.started_sim and monitor.sim_status is not None and not monitor.sim_status.running

    def _hold(self, monitor: MissionMonitor, executor, procs: ProcessGroup) -> None:
        serving = getattr(self.args, "serve", False) and not self.args.hold
        if serving:
            pacing = "realtime" if self.args.realtime else "lockstep, at the realtime pace while every robot is parked"
            self._say("mrnav: mission over; serving goals (mrnav-goal --robot NAME X Y, or /<robot>/goal_pose), "
                      f"pacing unchanged ({pacing}); in another shell "
                      f"'export {self._shell_env()}'. Ctrl-C ends.")
        else:
            self._call(monitor.realtime_client, SetBool.Request(data=True), executor, 2.0)
            tool = Path(sys.executable).parent / "mrnav-topic"
            ros2 = Path(sys.executable).parent / "ros2"
            self._say("mrnav: mission over; graph held in realtime with the robots parked. Inspect it from another "
                      f"shell after 'export {self._shell_env()}' with '{tool} topic list'"
                      + (f" or '{ros2} topic echo /robot1/odom' (that starts a ros2 daemon, which outlives this run: "
                         f"'{ros2} daemon stop' ends it)" if ros2.exists() else "") + ". Ctrl-C ends.")
        last_print, was_moving = time.monotonic(), False
        paused_since: Optional[float] = None
        while not self.stop.requested:
            executor.spin_once(timeout_sec=0.1)
            if not self._check_processes(procs, monitor):
                break
            now = time.monotonic()
            if serving:  # the results cover the served goals: their re-plans' pauses too
                paused_since = self._count_pause(monitor, paused_since, now)
            if serving and not self.args.quiet and now - last_print >= 0.5:
                # the progress line while a served goal is driven, and once more when the last robot stops
                moving = any(monitor.state_of(n) in MOVING_STATES for n in self.scenario.robot_names)
                if moving or was_moving:
                    last_print = now
                    self._say(self._progress_line(monitor, self._dead_robots(procs)))
                was_moving = moving
        if serving:
            self.t_end_wall = time.monotonic()  # the results cover the served goals: wall time as simulated time
            if paused_since is not None:
                self.paused_wall += self.t_end_wall - paused_since

    # ------------------------------------------------------------------ report
    def _report(self, monitor: MissionMonitor, procs: ProcessGroup, exits: dict[str, str]) -> int:
        plan_path = self.out / "plan.json"
        try:
            plan_report = json.loads(plan_path.read_text()) if plan_path.exists() else {}
        except (OSError, json.JSONDecodeError):
            plan_report = {}
        self._plan_report = plan_report
        logs = monitor.logs()
        if self.sim_time_end is not None:  # --hold: the parked time after the mission is not part of the run
            logs = [log.until(self.sim_time_end) for log in logs]
        for log in logs:
            log.write_csv(self.out / f"{log.name}.csv")
        seen = {log.name for log in logs if len(log.t)}  # a launcher that missed the mission saw no step of it
        reached = {n: monitor.state_of(n) == GOAL_REACHED and n in seen for n in self.scenario.robot_names}
        if self.task_runner is not None:  # a robot whose last task was not reached is not at its measured goal
            for n, ok in self.task_runner.schedule.last_reached().items():
                reached[n] = reached[n] and ok
        wall = (self.t_end_wall or time.monotonic()) - (self.t_start_wall or time.monotonic())
        sim_time = self.sim_time_end if self.sim_time_end is not None else monitor.sim_time
        homing = {n: monitor.homing_steps(n, sim_time) for n in self.scenario.robot_names}
        scored = self.scenario
        if self.task_runner is not None:  # per-robot figures against each robot's last task goal
            from mrnav_sim.launch.task_list import final_goals

            scored = final_goals(self.scenario, self.tasks)
        elif getattr(self.args, "serve", False):  # ... against where each robot's last plan ends (its last goal)
            from mrnav_sim.launch.task_list import served_goals

            names = self.scenario.robot_names
            scored = served_goals(self.scenario, {n: monitor.plan_end(n) for n in names},
                                  headings={n: monitor.plan_end_heading(n) for n in names})
        self._scored = scored
        metrics = mission_metrics(scored, logs, reached, plan_report, monitor.missed(), sim_time,
                                  max(wall, 0.0), homing, task_run=self.task_runner is not None)
        self._goal_results = monitor.served_results()
        add_goal_results(metrics, self._goal_results)
        for n, result in self._goal_results.items():  # measured against where it stopped: say so
            if result == "canceled":
                self.notes.append(f"{n}: its last goal served was canceled; it is measured against where its last "
                                  f"plan ends, where it stopped")
            elif result == "aborted":
                self.notes.append(f"{n}: its last goal served was aborted (given up on the way); it is measured "
                                  f"against where its last plan ends, where it stopped")
            elif result == "rejected":
                self.notes.append(f"{n}: its last goal served was refused; it is measured against where its last "
                                  f"plan ends (its scenario goal, or an earlier goal's)")
        if self.task_runner is not None:
            from mrnav_sim.launch.task_list import task_metrics

            metrics["tasks"] = task_metrics(self.task_runner.schedule, monitor.poses, self.scenario.sample_time,
                                            sim_time)
            metrics["all_reached"] = bool(metrics["all_reached"] and all(t["reached"] for t in metrics["tasks"]))
            for t in metrics["tasks"]:
                if not t["reached"]:
                    self.failures.setdefault(f"task {t['index']}", f"{t['robot']}: {t['result']}"
                                             + (f": {t['reason']}" if t["reason"] else ""))
        last_task_failed = set() if self.task_runner is None else \
            {n for n, ok in self.task_runner.schedule.last_reached().items() if not ok}
        for n in self.scenario.robot_names:
            if not reached[n] and monitor.state_of(n) == FAULT:  # (the first fault ends the wait: the others here)
                when = "" if self.started_sim else " before the start"
                self.failures.setdefault(n, f"controller FAULT{when}: {monitor.status[n].message}")
            if not reached[n] and n not in last_task_failed:  # (its failed last task is named above)
                dist = monitor.distance_to_goal(n, scored.task(n).goal)
                where = "never moved: no simulation step ran" if dist != dist else f"{dist:.2f} m away"
                state = STATE_NAMES.get(monitor.state_of(n), "no controller status received")
                self.failures.setdefault(n, f"did not reach its goal ({where}; controller: {state})")
            if monitor.cmd_limit_violations[n]:
                self.notes.append(f"{n}: {monitor.cmd_limit_violations[n]} wheel commands above the limit")
        for ev in metrics["collisions"]:
            self.failures.setdefault("collision", f"{ev['kind']} contact of {', '.join(ev['robots'])} at "
                                                  f"t = {ev['t_s']:.1f} s ({100 * ev['depth_m']:.1f} cm deep)")
        if metrics["disturbances"]:
            drift = max((r["max_odom_drift_m"] for r in metrics["robots"]), default=0.0)
            self.notes.append(f"disturbances on ({', '.join(active_keys(metrics['disturbances']))}); "
                              f"errors above are against the true pose; largest odometry drift {100 * drift:.2f} cm")
        tracebacks = procs.tracebacks()
        for name, tail in tracebacks.items():
            self.notes.append(f"traceback in {name}:\n{tail}")
        metrics["failures"] = dict(self.failures)
        metrics["paused_wall_time_s"] = round(self.paused_wall, 3)
        metrics["controller"] = self._controller_used()
        metrics["node_exits"] = exits
        metrics["node_peak_rss_mb"] = {k: round(v, 1) for k, v in procs.last_peak_rss_mb.items()}
        metrics["node_cpu_s"] = {k: round(v, 2) for k, v in procs.last_cpu_s.items()}
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if self.recorder is not None:
            self._close_bag(metrics, plan_report)
        figures = []  # (none without a simulation step)
        if not self.args.no_plots and any(len(log.t) for log in logs):
            try:
                from mrnav_sim.launch.report_plots import write_figures

                figures = write_figures(self.scenario, logs, plan_report, self.out, self._scored)
                self.notes.append("figures: " + ", ".join(p.name for p in figures))
            except Exception as exc:  # noqa: BLE001 - figures never hide the metrics
                self.notes.append(f"figures failed: {exc}")
        failed_plan = self.out / FAILURE_FILE  # the planner node's report of a failed plan: where, between whom
        if not self.args.no_plots and failed_plan.is_file():
            try:
                from mrnav_sim.launch.plan_failure import plot_plan_failure

                plot_plan_failure(self.scenario, json.loads(failed_plan.read_text()), self.out / FAILURE_FIGURE)
                figures.append(self.out / FAILURE_FIGURE)
                self.notes.append(f"figure: {FAILURE_FIGURE} (where the plan failed)")
            except Exception as exc:  # noqa: BLE001 - figures never hide the metrics
                self.notes.append(f"the failed plan's figure failed: {exc}")
        delays = {r.get("name"): r.get("start_delay_s") for r in self._plan_report.get("robots", [])}
        for line in summary_lines(metrics, delays, self.notes, self.failures, self.out,
                                  plots=bool(figures), bag=not self.args.no_bag):
            self._say(line)
        ok = metrics["all_reached"] and not metrics["collisions"] and not self.failures
        return 0 if ok else 1

    def _close_bag(self, metrics: dict, plan_report: dict) -> None:
        """Finish the bag with what a report needs beyond the messages (see :mod:`mrnav_sim.record.bag_run`)."""
        from mrnav_sim.record.bag_run import write_run_data

        try:
            scenario_text = self.scenario_path.read_text()
        except OSError:
            scenario_text = ""
        if self.scenario.map_file is not None:  # the map written out: the bag reads back without the map files
            from mrnav_sim.model.scenario import self_contained

            scenario_text = dump_yaml(self_contained(self.scenario), sort_keys=False)
        # What the recorder received and has not yet taken (it lags the graph with many robots), then the check
        # that every recorded odometry sample has its controller's answers.
        if not self.recorder_thread.settle(BAG_QUIET_S, BAG_SETTLE_S):
            self.notes.append(f"bag: the recorder still took messages {BAG_SETTLE_S:.0f} s after the end; closed anyway")
        late = self.recorder.unanswered(self.failures)
        if late and "sim" in getattr(self.args, "only", PARTS) and not self.stop.requested:
            self.notes.append(f"bag: fewer messages than odometry samples: {', '.join(late)}")
        self.recorder_thread.stop()
        if self.recorder_thread.error is not None:  # the bag lacks what came after: a failed run, not a note
            self.failures["bag"] = f"the recorder failed: {self.recorder_thread.error!r}; the bag lacks what came after"
            metrics["failures"] = dict(self.failures)
            (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        write_run_data(self.recorder.writer, scenario_text, plan_report, metrics, self.sim_time_end,
                       self._scored, self._goal_results, self.scenario.map_from)
        self.recorder.close()
        counts = self.recorder.writer.counts
        self.notes.append(f"bag: {sum(counts.values())} messages on {len(counts)} topics in {self.out / 'bag'}")
        for name, why in sorted(self.recorder.skipped.items()):
            self.notes.append(f"bag: {name} not recorded: {why}")
