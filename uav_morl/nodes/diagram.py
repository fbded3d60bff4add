"""The node graph as a picture, drawn from the nodes' own declarations (so it cannot drift from the code).

``uav-morl topics diagram --out docs/node_graph.png``.
"""

from pathlib import Path

from uav_morl.nodes.device_node import Devices
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.scheduler_node import Scheduler
from uav_morl.nodes.sim_node import Simulator
from msg_adapters.topics import TOPICS

NODE_CLASSES = (Simulator, Devices, Scheduler, PolicyServer)
OUTSIDE = "anyone\n(uav-morl preference,\nros2 topic pub)"
VIEWERS = "viewers / recorder\n(RViz, Rerun, bags)"


def ros_type(cls) -> str:
    package, kind, _, name = cls.__idl_typename__.split("::")
    return f"{package}/{name.rstrip('_')}"


def edges() -> list[tuple[str, str, str]]:
    """(publisher, topic, subscriber) for every topic; nobody subscribing means the viewers."""
    out = []
    for topic in TOPICS:
        pubs = [c.name for c in NODE_CLASSES if topic in c.publishes] or [OUTSIDE]
        subs = [c.name for c in NODE_CLASSES if topic in c.subscribes] or [VIEWERS]
        out += [(p, topic, s) for p in pubs for s in subs if p != s]
    return out


def draw(path: str | Path) -> Path:
    """Topics in the middle column (name and type), nodes on both sides, an arrow per publisher and subscriber."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    topics = [t for t in TOPICS if t != "/mission/status"]
    ty = {t: 0.95 - i * (0.9 / (len(topics) - 1)) for i, t in enumerate(topics)}
    places = {"sim_node": (0.1, 0.55), OUTSIDE: (0.1, 0.12), VIEWERS: (0.9, 0.95), "device_node": (0.9, 0.68),
              "scheduler_node": (0.9, 0.42), "policy_node": (0.9, 0.14)}
    colours = {"sim_node": "#c0504d", "device_node": "#4f81bd", "scheduler_node": "#9bbb59",
               "policy_node": "#8064a2", OUTSIDE: "#777777"}
    fig, ax = plt.subplots(figsize=(13, 8.5))
    ax.set_axis_off()
    ax.set_xlim(0, 1)
    ax.set_ylim(0.0, 1.02)
    for pub, topic, sub in edges():
        if topic not in ty:
            continue
        (px, py), (sx, sy), y = places[pub], places[sub], ty[topic]
        c = colours.get(pub, "#777777")
        ax.annotate("", xy=(0.5 - 0.16 if px < 0.5 else 0.5 + 0.16, y), xytext=(px + (0.07 if px < 0.5 else -0.07), py),
                    arrowprops=dict(arrowstyle="-", color=c, lw=1.1, alpha=0.8))
        ax.annotate("", xy=(sx + (0.07 if sx < 0.5 else -0.07), sy), xytext=(0.5 + 0.16 if sx > 0.5 else 0.5 - 0.16, y),
                    arrowprops=dict(arrowstyle="-|>", color=c, lw=1.1, alpha=0.8))
    for t, y in ty.items():
        spec = TOPICS[t]
        ax.text(0.5, y, f"{t}\n{ros_type(spec.type)}{'  (latched)' if spec.latched else ''}", ha="center",
                va="center", fontsize=7.5, family="monospace",
                bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="#aab", lw=0.8))
    for name, (x, y) in places.items():
        node = name in {c.name for c in NODE_CLASSES}
        ax.text(x, y, name, fontsize=11 if node else 8, ha="center", va="center", weight="bold" if node else None,
                color="white" if node else "black",
                bbox=dict(boxstyle="round,pad=0.6", fc=colours.get(name, "#eeeeee"), ec="#555"))
    ax.text(0.5, 0.0, "every node also publishes /mission/status (diagnostic_msgs/DiagnosticArray, latched); "
            "arrows are coloured by publisher", ha="center", fontsize=8, style="italic")
    ax.set_title("uav_morl node graph — ROS 2 topic names and types (over DDS: rt/<topic>, pkg::msg::dds_::Type_)",
                 fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path
