"""solver_node under load: lost messages and input-to-object_pose latency vs a trivial relay node.

    python bench/bench_nodes.py                      # 1 kHz for 10 s, both executors, rate sweep
    python bench/bench_nodes.py --rate 1000 --duration 10 --executors single --no-sweep

Four processes on a private ROS_DOMAIN_ID (localhost only):
- feeder: publishes JointState (reliable, depth 10, like joint_state_broadcaster) at ``--rate``,
  header.stamp = wall clock at publish time; the angles swing smoothly (8 deg +- 20 deg at 0.25 Hz,
  always a valid grasp, so every input yields an object_pose);
- solver_node (``python -m softfinger_ros.nodes.solver_node --executor X``);
- relay: a trivial rclpy node, JointState in -> PoseStamped out with the same stamp and the same
  QoS as solver_node, on the same executor type;
- receiver: subscribes object_pose and relay_pose (reliable, depth 1000) and records, per message,
  wall clock at reception minus header.stamp.

Both nodes are fed by the same messages at the same time, so they share the machine's load; the
latency ratio solver/relay is the solver node's overhead. Results are printed as a table and
written as JSON (``--json``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------------------------------------
# roles (each runs in its own process)
# ---------------------------------------------------------------------------------------------
def _qos():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def run_relay(executor_name: str) -> None:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from softfinger_ros.nodes.solver_node import OUTPUT_QOS, input_qos, spin

    class Relay(Node):
        def __init__(self):
            super().__init__("relay")
            self.pub = self.create_publisher(PoseStamped, "relay_pose", OUTPUT_QOS)
            self.create_subscription(JointState, "joint_states", self.on_msg, input_qos(1000))

        def on_msg(self, msg):
            out = PoseStamped()
            out.header.stamp = msg.header.stamp
            out.header.frame_id = "gripper_base"
            out.pose.position.x = msg.position[0]
            out.pose.orientation.w = 1.0
            self.pub.publish(out)

    rclpy.init()
    spin(Relay(), executor_name)


def run_feeder(rate: float, duration: float, subscribers: int) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("feeder")
    pub = node.create_publisher(JointState, "joint_states", 10)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < subscribers:
        if time.monotonic() > deadline:
            raise SystemExit("feeder: subscribers never matched")
        time.sleep(0.01)
    time.sleep(1.0)           # let the other side of every match settle as well
    n = int(round(rate * duration))
    period = 1.0 / rate
    msg = JointState()
    msg.name = ["right_finger_joint", "left_finger_joint"]
    close, amp, w = math.radians(8.0), math.radians(20.0), 2 * math.pi * 0.25
    start = time.perf_counter()
    late = 0
    for i in range(n):
        target = start + i * period
        while True:
            now = time.perf_counter()
            if now >= target:
                break
            if target - now > 0.0003:
                time.sleep(target - now - 0.0002)
        if now - target > period:
            late += 1
        a = amp * math.sin(w * i * period)
        msg.position = [close + a, close - a]
        ns = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        pub.publish(msg)
    elapsed = time.perf_counter() - start
    pub.wait_for_all_acked()
    print(json.dumps({"sent": n, "elapsed": elapsed, "achieved_rate": n / elapsed,
                      "late": late}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def run_receiver(expected: int, timeout: float) -> None:
    import rclpy
    from geometry_msgs.msg import PoseStamped

    rclpy.init()
    node = rclpy.create_node("receiver")
    lat = {"object_pose": [], "relay_pose": []}
    stamps = {"object_pose": set(), "relay_pose": set()}

    def make(topic):
        def cb(msg):
            now = time.time_ns()
            s = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            lat[topic].append(now - s)
            stamps[topic].add(s)
        return cb

    subs = [node.create_subscription(PoseStamped, t, make(t), _qos()) for t in lat]
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()      # the lightest way to take 2 kHz in Python
    executor.add_node(node)
    deadline = time.monotonic() + 60.0
    while any(sub.get_publisher_count() < 1 for sub in subs):   # both producers discovered
        if time.monotonic() > deadline:
            raise SystemExit("receiver: publishers never matched")
        executor.spin_once(timeout_sec=0.05)
    settle = time.monotonic() + 1.0          # and the publishers' side of the match
    while time.monotonic() < settle:
        executor.spin_once(timeout_sec=0.05)
    print("ready", flush=True)
    first = None
    end = time.monotonic() + 60.0 + timeout
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        got = min(len(v) for v in lat.values())
        if first is None and max(len(v) for v in lat.values()) > 0:
            first = time.monotonic()
            end = first + timeout
        if got >= expected:
            break
    print(json.dumps({t: {"received": len(v), "unique": len(stamps[t]), "latency_ns": v}
                      for t, v in lat.items()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


# ---------------------------------------------------------------------------------------------
# orchestration
# ---------------------------------------------------------------------------------------------
def _percentile(values, q):
    if not values:
        return float("nan")
    s = sorted(values)
    k = (len(s) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def one_run(rate: float, duration: float, executor_name: str) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(101, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               RMW_IMPLEMENTATION=os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
               PYTHONUNBUFFERED="1")
    py, me = sys.executable, str(Path(__file__).resolve())
    procs = []
    try:
        solver = subprocess.Popen([py, "-m", "softfinger_ros.nodes.solver_node", "--executor",
                                   executor_name, "--ros-args", "--log-level", "error"],
                                  env=env, cwd=ROOT, stdout=subprocess.DEVNULL)
        relay = subprocess.Popen([py, me, "relay", "--executor", executor_name], env=env, cwd=ROOT,
                                 stdout=subprocess.DEVNULL)
        receiver = subprocess.Popen([py, me, "receiver", "--expected", str(int(round(rate * duration))),
                                     "--timeout", str(duration + 10.0)], env=env, cwd=ROOT,
                                    stdout=subprocess.PIPE, text=True)
        procs = [solver, relay, receiver]
        assert receiver.stdout.readline().strip() == "ready"
        feeder = subprocess.run([py, me, "feeder", "--rate", str(rate), "--duration", str(duration),
                                 "--subscribers", "2"], env=env, cwd=ROOT, capture_output=True,
                                text=True, timeout=duration + 120)
        if feeder.returncode != 0:
            raise RuntimeError(feeder.stderr)
        fed = json.loads(feeder.stdout.strip().splitlines()[-1])
        received = json.loads(receiver.stdout.readline())
        receiver.wait(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(2)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    out = {"rate": rate, "duration": duration, "executor": executor_name, "feeder": fed}
    for topic, name in (("object_pose", "solver"), ("relay_pose", "relay")):
        r = received[topic]
        lat_ms = [v / 1e6 for v in r["latency_ns"]]
        out[name] = {"received": r["received"], "lost": fed["sent"] - r["unique"],
                     "p50_ms": _percentile(lat_ms, 0.5), "p99_ms": _percentile(lat_ms, 0.99),
                     "max_ms": max(lat_ms) if lat_ms else float("nan")}
    out["p50_ratio"] = out["solver"]["p50_ms"] / out["relay"]["p50_ms"]
    out["p99_ratio"] = out["solver"]["p99_ms"] / out["relay"]["p99_ms"]
    return out


def _row(r: dict) -> str:
    s, q = r["solver"], r["relay"]
    return (f"{r['executor']:>7} {r['rate']:7.0f} {r['duration']:5.1f} {r['feeder']['achieved_rate']:8.0f} "
            f"{s['lost']:6d} {q['lost']:6d} {s['p50_ms']:8.3f} {q['p50_ms']:8.3f} {r['p50_ratio']:6.2f} "
            f"{s['p99_ms']:8.3f} {q['p99_ms']:8.3f} {r['p99_ratio']:6.2f}")


HEADER = (f"{'exec':>7} {'rate':>7} {'dur':>5} {'achieved':>8} {'lost':>6} {'lostR':>6} "
          f"{'p50[ms]':>8} {'p50R':>8} {'ratio':>6} {'p99[ms]':>8} {'p99R':>8} {'ratio':>6}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="role")
    p = sub.add_parser("relay")
    p.add_argument("--executor", default="single")
    p = sub.add_parser("feeder")
    p.add_argument("--rate", type=float)
    p.add_argument("--duration", type=float)
    p.add_argument("--subscribers", type=int, default=2)
    p = sub.add_parser("receiver")
    p.add_argument("--expected", type=int)
    p.add_argument("--timeout", type=float)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--executors", default="single,events")
    parser.add_argument("--repeat", type=int, default=1, help="repeat the main comparison")
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--sweep", default="1000,1500,2000,3000,4000")
    parser.add_argument("--sweep-duration", type=float, default=5.0)
    parser.add_argument("--json", type=Path, default=None)
    args, ros_args = parser.parse_known_args(argv)
    if args.role == "relay":
        return run_relay(args.executor)
    if args.role == "feeder":
        return run_feeder(args.rate, args.duration, args.subscribers)
    if args.role == "receiver":
        return run_receiver(args.expected, args.timeout)

    results = {"main": [], "sweep": []}
    print(f"solver_node vs relay, fed at {args.rate:.0f} Hz for {args.duration:.0f} s "
          f"({os.cpu_count()} CPUs, load average before: {os.getloadavg()[0]:.2f})")
    results["cpus"], results["loadavg_before"] = os.cpu_count(), os.getloadavg()[0]
    print(HEADER)
    for _ in range(args.repeat):
        for ex in args.executors.split(","):
            r = one_run(args.rate, args.duration, ex)
            results["main"].append(r)
            print(_row(r), flush=True)
    if not args.no_sweep:
        best = min(results["main"], key=lambda r: (r["solver"]["lost"], r["solver"]["p50_ms"]))["executor"]
        print(f"\nrate sweep ({best} executor, {args.sweep_duration:.0f} s per rate)")
        print(HEADER)
        for rate in (float(x) for x in args.sweep.split(",")):
            r = one_run(rate, args.sweep_duration, best)
            results["sweep"].append(r)
            print(_row(r), flush=True)
        lossless = [r["rate"] for r in results["sweep"]
                    if r["solver"]["lost"] == 0 and r["feeder"]["achieved_rate"] > 0.95 * r["rate"]]
        results["max_lossless_rate"] = max(lossless) if lossless else None
        print(f"\nhighest rate without loss: {results['max_lossless_rate']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
