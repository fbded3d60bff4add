"""The rclpy runtime: the same node logic under ROS 2 Jazzy (``ros2 run uav_morl sim_node``).

Deliberately thin, in the shape of ros2/demos' ``talker_qos``: a ROS context around the run, one rclpy node that
declares its parameters and creates its publishers and subscriptions, a single-threaded executor that spins until
the node is finished (rclpy's EventsExecutor, or its SingleThreadedExecutor: :func:`make_executor`), and Ctrl-C /
SIGTERM (rclpy's own signal handlers, which shut the context down) ending it cleanly, as over Cyclone DDS: the node
is closed and its report logged, exit status 0.

* Messages cross as CDR bytes: subscriptions are ``raw=True`` and publishers are handed the bytes of the
  :mod:`msg_adapters` IdlStruct — the CDR rclpy's own message classes read and write (checked both ways in the
  tests; the two differ only in padding bytes, which CDR leaves unspecified) — so no field-by-field conversion
  exists to drift.
* Ticks: the node is ticked after every message it handles and at the time ``tick`` asked for, by one rclpy timer
  — the executor sleeps until data or that deadline, as the Cyclone runtime's WaitSet does. The timer is re-armed
  only for a sooner tick or after it fired: re-arming wakes the executor's timer thread, and a lockstep slot ends
  a dozen handlers (a later tick asked for leaves the timer to fire early; the node is ticked and asks again).
* Parameters are declared from the node's parameter dataclass with ``ParameterDescriptor``s (type, range,
  read-only, description: :func:`uav_morl.nodes.params.param`), so ``--ros-args --params-file params/mission.yaml``,
  ``-p key:=value`` and ``ros2 param describe/get/set`` work as usual; relative paths resolve against the folder
  of the parameter file (as over DDS), else the installed ``share/uav_morl/params``. A parameter that may change
  while the node runs goes to ``Node.set_parameter``, whose refusal is the service's answer.
"""

import array
import importlib
import os
import signal
import sys
import time
import traceback
import typing
from contextlib import contextmanager
from pathlib import Path

from msg_adapters.conversions import MalformedMessage
from msg_adapters.encoded import Encoded
from msg_adapters.topics import TOPICS, reader_depth, writer_depth
from uav_morl.nodes.factory import build_node
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import NodeParameterError, declared, params_class
from uav_morl.runtime.discovery import configure_fastdds
from uav_morl.runtime.ending import ACK_SECONDS, drain_bound
from uav_morl.runtime.log_format import console_line

REARM_SLACK_SECONDS = 1e-4          # a tick asked for this much sooner than the timer's: the timer stands
WAKE_SECONDS = 0.5                  # how soon the spin loop sees a stop asked by a signal


def ros_message_class(idl_type: type):
    """``geometry_msgs::msg::dds_::PoseStamped_`` → ``geometry_msgs.msg.PoseStamped``."""
    package, kind, _, name = idl_type.__idl_typename__.split("::")
    return getattr(importlib.import_module(f"{package}.{kind}"), name.rstrip("_"))


@contextmanager
def ros_context(args: list[str]):
    """``with rclpy.init(args=...)`` of later distributions (Jazzy's ``init`` returns nothing to enter), without
    rclpy's signal handlers: they shut the context down at once, and a recorder then loses the samples it has not
    taken yet. The runtime answers Ctrl-C and SIGTERM itself (:meth:`RclpyRuntime.stop`)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield
    finally:
        rclpy.try_shutdown()


# ---- parameters ----------------------------------------------------------------------------------------------
def parameter_type(kind):
    from rclpy.parameter import Parameter
    if typing.get_origin(kind) is list:
        return {str: Parameter.Type.STRING_ARRAY, float: Parameter.Type.DOUBLE_ARRAY,
                int: Parameter.Type.INTEGER_ARRAY, bool: Parameter.Type.BOOL_ARRAY}[typing.get_args(kind)[0]]
    return {bool: Parameter.Type.BOOL, int: Parameter.Type.INTEGER, float: Parameter.Type.DOUBLE,
            str: Parameter.Type.STRING}[kind]


def descriptor(f, kind):
    """The ``ParameterDescriptor`` of a node parameter (:func:`uav_morl.nodes.params.param`)."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    m = f.metadata
    d = ParameterDescriptor(description=m["about"], read_only=m["read_only"],
                            additional_constraints=m["constraints"], type=parameter_type(kind).value)
    if m["low"] is not None or m["high"] is not None:
        if kind is int:
            d.integer_range = [IntegerRange(from_value=int(m["low"]), to_value=int(m["high"]), step=1)]
        elif kind is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(m["low"]), to_value=float(m["high"]),
                                                         step=0.0)]
    return d


def declare_parameters(ros, cls) -> dict:
    """Declare every parameter of ``cls`` on the rclpy node; the values in force (overrides from the command line
    and parameter files, else the defaults). An override no parameter of the node takes is refused, as over DDS."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in declared(cls):
        default = f.default_factory() if callable(f.default_factory) else f.default
        kind = hints[f.name]
        if default == []:                  # rclpy infers an empty list's type wrongly: declare the type alone
            p = ros.declare_parameter(f.name, parameter_type(kind), descriptor(f, kind))
        else:
            p = ros.declare_parameter(f.name, float(default) if kind is float else default, descriptor(f, kind))
        values[f.name] = default if p.value is None else _plain(p.value)
    known = set(values) | {"use_sim_time", "start_type_description_service"}
    unknown = sorted(k for k in ros._parameter_overrides if k not in known and not k.startswith("qos_overrides."))
    if unknown:
        raise NodeParameterError(f"{ros.get_name()}: unknown parameter {unknown[0]!r} "
                                 f"(value {ros._parameter_overrides[unknown[0]].value!r})")
    return values


def shadowed_overrides(name: str, argv: list[str]) -> list[str]:
    """Bare ``-p key:=value`` overrides that a parameter file's section for this node takes precedence over: rcl
    reads ``key:=value`` as a ``/**`` entry, and a node's own entry beats ``/**`` whatever the order. ROS 2's
    rule, kept; the node says so, since the override then does nothing."""
    from uav_morl.ros_params import read_parameter_file
    bare = [argv[i + 1].split(":=", 1)[0] for i, a in enumerate(argv[:-1])
            if a in ("-p", "--param") and ":" not in argv[i + 1].split(":=", 1)[0]]
    own: set[str] = set()
    for i, a in enumerate(argv[:-1]):
        if a == "--params-file" and Path(argv[i + 1]).exists():
            own |= set(read_parameter_file(argv[i + 1]).get(name, {}))
    return [key for key in bare if key in own]


def params_base(argv: list[str]) -> str:
    """Where relative paths of the parameters resolve: the last ``--params-file``'s folder, as over DDS."""
    files = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]
    if files:
        return str(Path(files[-1]).resolve().parent)
    try:
        from ament_index_python.packages import get_package_share_directory
        return f"{get_package_share_directory('uav_morl')}/params"
    except Exception:                        # not installed as a ROS package: the repository's params/
        from uav_morl.scenario import PARAMS_DIR
        return str(PARAMS_DIR)


# ---- the runtime ---------------------------------------------------------------------------------------------
class RclpyRuntime:
    """One :class:`~uav_morl.nodes.node.Node` on one rclpy node: the node's ``Bus``, its subscriptions, its
    ticks and its parameters that may change while it runs."""

    def __init__(self, ros, node: Node, params_cls):
        from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.task import Future

        self.ros, self.node = ros, node
        self.logger = ros.get_logger()
        self.done = Future()
        self.stopping = False
        self.last_message = 0.0
        self.drain_from = 0.0            # a stop starts a drain's quiet period afresh
        self.armed_for: float | None = None  # when the tick timer fires next (monotonic), None: not armed

        def qos(topic, depth):              # the DDS runtime's rule (msg_adapters.topics), in rclpy's terms
            return QoSProfile(history=HistoryPolicy.KEEP_ALL if depth is None else HistoryPolicy.KEEP_LAST,
                              depth=depth or 1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL if TOPICS[topic].latched
                              else DurabilityPolicy.VOLATILE)

        # Without rclpy's default QoS-event handlers (a warning on incompatible QoS): each is one more entity in
        # the wait set the executor rebuilds at every wake-up, and they doubled its cost (two per endpoint; the
        # graph's QoS is fixed and compatible with ROS 2's defaults).
        quiet_pub = PublisherEventCallbacks(use_default_callbacks=False)
        quiet_sub = SubscriptionEventCallbacks(use_default_callbacks=False)
        self.publishers = {t: ros.create_publisher(ros_message_class(TOPICS[t].type), t, qos(t, writer_depth(t)),
                                                   event_callbacks=quiet_pub)
                           for t in node.publishes}
        self.subscribers = {t: ros.create_subscription(ros_message_class(TOPICS[t].type), t, self._delivery(t, handler),
                                                       qos(t, reader_depth(t, node.lossless)), raw=True,
                                                       event_callbacks=quiet_sub)
                            for t, handler in node.subscriptions().items()}
        self.timer = ros.create_timer(1.0, self._on_timer, autostart=False)
        hints = typing.get_type_hints(params_cls)
        self.settable = {f.name: parameter_type(hints[f.name]) for f in declared(params_cls)
                         if not f.metadata["read_only"]}
        if self.settable:
            ros.add_pre_set_parameters_callback(self._before_set)
            ros.add_on_set_parameters_callback(self._on_set)

    # --- the node's Bus -----------------------------------------------------------------------------------
    def publish(self, topic, msg) -> None:
        if TOPICS[topic].acked_before_replaced:
            from rclpy.duration import Duration
            self.publishers[topic].wait_for_all_acked(Duration(seconds=ACK_SECONDS))
        self.publishers[topic].publish(msg.cdr if isinstance(msg, Encoded) else msg.serialize())

    def matched(self, topic) -> int:
        return self.publishers[topic].get_subscription_count()

    def writers_matched(self, topic) -> int:
        return self.subscribers[topic].get_publisher_count()

    def log(self, level, text) -> None:
        # one call per severity: rclpy keys its once/throttle state by call site and refuses a site whose
        # severity changes between calls
        if level == "error":
            self.logger.error(text)
        elif level == "warn":
            self.logger.warning(text)
        else:
            self.logger.info(text)

    # --- messages and ticks -------------------------------------------------------------------------------
    def _delivery(self, topic, handler):
        """The per-sample guard, as over Cyclone DDS: the bytes are decoded here; a sample that does not decode is
        refused and counted (:meth:`Node.refused_sample`), one over ``MAX_SAMPLE_BYTES`` is refused undecoded
        (``oversized``), and no handler's exception leaves the callback (:meth:`Node.receive`)."""
        # one argument, not (data, MessageInfo): this rclpy's EventsExecutor fails on a callback that takes the
        # MessageInfo ("SystemError: null argument to internal routine"), so the arrival is this callback's time
        def callback(data: bytes):
            self.last_message = time.monotonic()
            try:
                if self.node.raw:
                    handler(data)
                else:
                    self.node.receive(topic, handler, data, time.time_ns())   # refusals are counted there
            except Exception:               # a bug: say so, keep the node alive (as the DDS runtime does)
                self.log("error", f"handler of {topic} failed:\n{traceback.format_exc()[-4000:]}")
            self._tick()
        return callback

    def stop(self, *_signal) -> None:
        """Ctrl-C or SIGTERM: the spin loop ends at its next wake-up, what has arrived is handled, then it leaves."""
        self.stopping = True
        self.drain_from = time.monotonic()

    def _on_timer(self):
        self.armed_for = None
        self._tick()

    def _tick(self):
        if self.done.done():
            return
        now = time.monotonic()
        self.node.refusals_due(now)          # refusal counts reach /mission/status, as over Cyclone DDS
        delay = max(self.node.tick(now), 0.0)
        if self.node.finished:
            self.timer.cancel()
            self.done.set_result(True)
            return
        due = now + delay
        if self.armed_for is None or due < self.armed_for - REARM_SLACK_SECONDS:
            self.timer.timer_period_ns = int(delay * 1e9)
            self.timer.reset()               # the next tick: ``delay`` from now, unless a message comes first
            self.armed_for = time.monotonic() + delay

    # --- parameters set while running ---------------------------------------------------------------------
    def _before_set(self, parameters):
        """A preference typed ``[1, 0]`` arrives as integers: take it as the numbers it is (as /preference
        would). A value of another type is refused by rclpy's type check, after this: the node counts it here."""
        from rclpy.parameter import Parameter
        out = []
        for p in parameters:
            wanted = self.settable.get(p.name)
            if wanted == Parameter.Type.DOUBLE_ARRAY and p.type_ == Parameter.Type.INTEGER_ARRAY:
                p = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in p.value])
            elif wanted is not None and p.type_ != wanted:
                try:
                    self.node.set_parameter(p.name, _plain(p.value))
                except Exception:
                    pass                    # counted and logged by the node; rclpy answers with the type error
            out.append(p)
        return out

    def _on_set(self, parameters):
        from rcl_interfaces.msg import SetParametersResult
        for p in parameters:
            if p.name in self.settable:
                try:
                    self.node.set_parameter(p.name, _plain(p.value))
                except MalformedMessage as err:
                    return SetParametersResult(successful=False, reason=str(err))
                except Exception:           # a bug: say so, refuse, keep the node alive
                    self.log("error", f"setting {p.name} failed:\n{traceback.format_exc()}")
                    return SetParametersResult(successful=False, reason=f"setting {p.name} failed (see its log)")
        return SetParametersResult(successful=True)

    # --- running --------------------------------------------------------------------------------------------
    def spin(self, executor) -> None:
        """Until the node is finished; then what has already arrived is handled, and what was published is
        acknowledged, before the caller leaves."""
        from rclpy.duration import Duration
        import rclpy
        self.node.start(self)
        self._tick()
        while rclpy.ok() and not self.done.done() and not self.stopping:
            # bounded: this rclpy's EventsExecutor spins without end (and at full CPU) when given no timeout; and
            # short, so that a stop asked by a signal is seen within WAKE_SECONDS
            executor.spin_until_future_complete(self.done, timeout_sec=WAKE_SECONDS)
        longest, quiet = drain_bound(self.node.lossless)
        end = time.monotonic() + longest
        while time.monotonic() < end and time.monotonic() - max(self.last_message, self.drain_from) < quiet:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + ACK_SECONDS
        for p in self.publishers.values():          # one bound for all (runtime.ending)
            p.wait_for_all_acked(Duration(seconds=max(end - time.monotonic(), 0.0)))


def make_executor():
    """The EventsExecutor of rclpy where this rclpy has it, unless ``UAV_MORL_EXECUTOR=single`` asks for the
    SingleThreadedExecutor. Both spin the node the same way; the EventsExecutor keeps its entities in a C++ event
    queue where the SingleThreadedExecutor rebuilds a wait set in Python at every wake-up, and a lockstep slot is
    about ten wake-ups: measured on 2 cores, a message round trip takes 0.24 ms with it, 1.6 ms without."""
    from rclpy.executors import SingleThreadedExecutor
    if os.environ.get("UAV_MORL_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def _plain(value):
    """A parameter's value as the node's parameter dataclass holds it (rclpy gives arrays as ``array.array``)."""
    return list(value) if isinstance(value, (list, tuple, array.array)) else value


def run_with_rclpy(name: str, argv: list[str]) -> int:
    """``ros2 run uav_morl <name> --ros-args ...``: run the node until it is finished, Ctrl-C or SIGTERM."""
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node as RosNode

    cls = params_class(name)
    # Fast DDS hands each sample to a sending thread unless told to send it from publish(): one thread hop less
    # on each of a slot's four exchanges (measured on the SingleThreadedExecutor: 94 → 141 lockstep slots/s); the
    # user's choice stands
    os.environ.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")
    configure_fastdds()
    with ros_context([name] + argv):
        ros = RosNode(name)
        for key in shadowed_overrides(name, argv):
            ros.get_logger().warning(f"-p {key}:=... is overridden by this node's section of the parameter file "
                                     f"(ROS 2 gives it precedence); to override it, write -p {name}:{key}:=...")
        node = None
        try:
            try:
                params = cls(node=name, base_dir=params_base(argv), **declare_parameters(ros, cls))
            except ParameterException as err:          # a type or range rclpy refused: one line, like ours
                raise NodeParameterError(f"{name}: {err}") from None
            node = build_node(name, params)
            runtime = RclpyRuntime(ros, node, cls)
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, runtime.stop)
        except BaseException:                          # a Ctrl-C meanwhile too: the node is closed (a bag's footer)
            if node is not None:
                node.close()
            ros.destroy_node()
            raise
        node_name = ros.get_name()
        executor = make_executor()
        executor.add_node(ros)
        try:
            runtime.spin(executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass                                       # Ctrl-C, SIGTERM, or the context shut down: stop cleanly
        finally:
            node.close()
            for line in node.report():
                if rclpy.ok():                         # finished: the node's logger, to the console and /rosout
                    runtime.log("info", line)
                else:                                  # a signal shut the context, and /rosout, down already
                    print(console_line("info", node_name, line), file=sys.stderr, flush=True)
            executor.remove_node(ros)
            ros.destroy_node()
    return 0
