"""The bag tools against a yardstick checkout, in the same run: prints, asserts nothing.

    .venv/bin/python benchmarks/bench_bag_tools.py --yardstick CHECKOUT [--bag RUN.mcap] [--repeats N]
                                                   [--rates 10,15,20,0] [--skip-rerun] [--skip-recorder] [--keep DIR]

Without ``--bag`` it records a 10 s lockstep run of the baseline scenario with ``./run.sh`` (this
tree). Each tree's code runs in a fresh interpreter of this venv with its ``src/*`` first on
PYTHONPATH (as ``bench_runner.py --yardstick`` does), the two trees alternating.

- the offline re-run (``analyze_bag --rerun``'s ``run()``: read the parameters, feed the inputs to a
  ControlLoop, read the recorded commands, compare, write rerun.csv/json), its wall time and x real
  time (bag seconds / wall seconds), median of ``--repeats``; the ratio this tree / yardstick;
- the recorder: the run's topics (but /clock, /rosout and /parameter_events, which the player's own
  nodes add to) played by this tree's player at each of ``--rates`` (0: as fast as it can) into each
  tree's recorder (``use_sim_time``, as a replay is recorded); what the new bag lacks against the source,
  message for message (count and bytes per topic), and the highest rate with nothing lost. ROS domains
  come from $AFC_TEST_ROS_DOMAINS (LOW-HIGH) if set.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from yardstick import tree_env

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / "adaptive_force_control"), str(ROOT / "src" / "adaptive_force_control_ros")]

from mcap.reader import make_reader  # noqa: E402

NOT_PLAYED = ("/clock", "/rosout", "/parameter_events")
#: the player's summary: what it achieved
ACHIEVED = re.compile(r"\d+ messages/s, [0-9.]+x real time")
#: runs in a fresh interpreter with a tree's sources first on the path: the re-run's wall time
RERUN_CODE = """
import argparse, json, sys, time
from pathlib import Path
try:
    from adaptive_force_control_ros.analysis import bag_rerun
except ImportError:  # a checkout from before the ROS package's parts
    from adaptive_force_control_ros import bag_rerun
args = argparse.Namespace(
    bag=Path(sys.argv[1]), out=Path(sys.argv[2]), set=[], scenario=None, controller="/adaptive_controller"
)
TOPICS = ["/joint_states", "/ft_sensor/wrench", "/reference", "/adaptive_controller/signals",
          "/adaptive_controller/estimates"]
if bag_rerun.__name__.endswith(".analysis.bag_rerun"):  # (the editable install lends this tree's new modules)
    from adaptive_force_control_ros.bags.bag_reading import open_bag
    def read_and_decode():
        bag = open_bag(args.bag)
        decoders = {topic: bag.decoder(topic) for topic in TOPICS}
        return sum(1 for message in bag.messages(TOPICS) if decoders[message.topic](message.data) is not None)
else:  # the tools read bags with mcap_ros2
    from mcap_ros2.reader import read_ros2_messages
    def read_and_decode():
        return sum(1 for message in read_ros2_messages(str(args.bag), topics=TOPICS, log_time_order=True)
                   if message.ros_msg is not None)
in_core = [0.0]
def timed(method):
    def call(*args, **kwargs):
        start = time.perf_counter()
        try:
            return method(*args, **kwargs)
        finally:
            in_core[0] += time.perf_counter() - start
    return call
bag_rerun.run(args)  # imports, caches and compiled kernels warm
start = time.perf_counter()
summary = bag_rerun.run(args)
seconds = time.perf_counter() - start
loop_class = bag_rerun.ControlLoop
for name in ("accept_state", "accept_wrench", "accept_reference", "compute", "watch", "estimates"):
    setattr(loop_class, name, timed(getattr(loop_class, name)))
start = time.perf_counter()
bag_rerun.run(args)
core = in_core[0] / (time.perf_counter() - start) * seconds  # the share of the ControlLoop's calls
start = time.perf_counter()
count = read_and_decode()
decoding = time.perf_counter() - start
print(json.dumps({"seconds": seconds, "loop_seconds": summary["rerun_seconds"], "decode_seconds": decoding,
                  "core_seconds": core,
                  "decoded": count, "samples": summary["rerun_samples"],
                  "max_diff": summary["max_abs_torque_difference"]}))
"""


def ros_env(tree: Path) -> dict[str, str]:
    low, high = (int(part) for part in os.environ.get("AFC_TEST_ROS_DOMAINS", "1-101").split("-"))
    return {
        **tree_env(tree),
        "ROS_DOMAIN_ID": str(random.randint(low, high)),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "AMENT_PREFIX_PATH": os.environ.get("AMENT_PREFIX_PATH", sys.prefix),
    }


def record_run(out: Path) -> Path:
    """A 10 s lockstep run of the baseline scenario recorded by ./run.sh (this tree)."""
    result = subprocess.run(
        ["./run.sh", "--duration", "10", "--out", str(out), "--no-figures"],
        cwd=ROOT,
        env=ros_env(ROOT),
        capture_output=True,
        text=True,
    )
    if result.returncode != 0:
        raise SystemExit(f"./run.sh failed:\n{result.stdout}\n{result.stderr}")
    return out / "run.mcap"


def bag_seconds(bag: Path) -> float:
    with bag.open("rb") as stream:
        statistics_record = make_reader(stream).get_summary().statistics
    return (statistics_record.message_end_time - statistics_record.message_start_time) * 1e-9


def messages(bag: Path, topics: list[str] | None = None) -> dict[str, list[bytes]]:
    """Payloads per topic in log-time order."""
    by_topic: dict[str, list[bytes]] = {}
    with bag.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=topics, log_time_order=True):
            by_topic.setdefault(channel.topic, []).append(message.data)
    return by_topic


def timed_rerun(tree: Path, bag: Path, out: Path) -> dict:
    result = subprocess.run(
        [sys.executable, "-c", RERUN_CODE, str(bag), str(out)],
        env=tree_env(tree),
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(result.stdout.strip().splitlines()[-1])


def bench_rerun(trees: dict[str, Path], bag: Path, repeats: int, out: Path) -> None:
    seconds = bag_seconds(bag)
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(repeats):
        for name, tree in trees.items():
            runs[name].append(timed_rerun(tree, bag, out / name.replace(" ", "_")))
    print(f"offline re-run of a {seconds:.1f} s bag ({runs['this tree'][0]['samples']} samples), median of {repeats}:")
    medians = {}
    for name, timings in runs.items():
        wall = statistics.median(run["seconds"] for run in timings)
        loop = statistics.median(run["loop_seconds"] for run in timings)
        decoding = statistics.median(run["decode_seconds"] for run in timings)
        core = statistics.median(run["core_seconds"] for run in timings)
        medians[name] = wall
        print(
            f"  {name:10s}: {wall:.3f} s, {seconds / wall:6.1f}x real time (the input loop {loop:.3f} s); "
            f"in the ControlLoop's calls {core:.3f} s, everything around them {wall - core:.3f} s "
            f"({seconds / (wall - core):.0f}x real time); reading and decoding the {timings[-1]['decoded']} "
            f"input and command messages alone {decoding:.3f} s; max |d tau| to the recorded commands "
            f"{timings[-1]['max_diff']:.1e}"
        )
    if len(medians) == 2:
        print(f"  ratio this tree / yardstick (wall time): {medians['this tree'] / medians['yardstick']:.3f}")


def recorded_count(path: Path, topics: list[str]) -> int:
    """Messages of ``topics`` in the file as it is now (0 while a read races the recorder's tail rewrite)."""
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # a torn tail while the recorder rewrites it: read again later
        return 0
    counts = summary.statistics.channel_message_counts
    return sum(counts.get(channel.id, 0) for channel in summary.channels.values() if channel.topic in topics)


def record_replay(
    tree: Path, bag: Path, topics: list[str], rate: float, total: int, out: Path
) -> tuple[Path, str, float | None]:
    """This tree's player at ``rate`` into ``tree``'s recorder; the new bag, the player's summary line and how
    long after the player's exit (it waits for its subscribers' acknowledgements) the recorder's file held all
    ``total`` messages (None: not within 20 s)."""
    env = ros_env(tree)
    recorded = out / "recorded.mcap"
    recorder_module = (
        "adaptive_force_control_ros.bags.recorder_node"
        if (tree / "src/adaptive_force_control_ros/adaptive_force_control_ros/bags").is_dir()
        else "adaptive_force_control_ros.recorder_node"
    )
    recorder = subprocess.Popen(
        [sys.executable, "-m", recorder_module, "--ros-args", "-p", f"output:={recorded}", "-p", "use_sim_time:=true"],
        env=env,
        stdout=(out / "recorder.log").open("w"),
        stderr=subprocess.STDOUT,
    )
    player_env = {**env, "PYTHONPATH": tree_env(ROOT)["PYTHONPATH"]}
    player_args = [str(bag), "--rate", f"{rate:g}", "--wait-for-subscribers", "1", "--topics", *topics]
    try:
        subprocess.run(
            [sys.executable, "-m", "adaptive_force_control_ros.replay.player_node", *player_args],
            env=player_env,
            stdout=(out / "player.log").open("w"),
            stderr=subprocess.STDOUT,
            timeout=600,
            check=True,
        )
        ended = time.monotonic()
        caught_up = None
        while time.monotonic() - ended < 20.0:
            if recorded_count(recorded, topics) >= total:
                caught_up = time.monotonic() - ended
                break
            time.sleep(0.05)
    finally:
        recorder.send_signal(2)
        recorder.wait(timeout=60)
    played = ACHIEVED.findall((out / "player.log").read_text())
    return recorded, (played[-1] if played else "no summary"), caught_up


def lost(source: dict[str, list[bytes]], recorded: dict[str, list[bytes]]) -> dict[str, int]:
    """Per topic, how many of the source's messages the recording lacks (its payloads, stamped, are unique);
    a recording that holds them all in another order counts as losing one."""
    missing = {}
    for topic, payloads in source.items():
        kept = recorded.get(topic, [])
        if kept != payloads:
            missing[topic] = max(1, sum((Counter(payloads) - Counter(kept)).values()))
    return missing


def bench_recorder(trees: dict[str, Path], bag: Path, rates: list[float], out: Path) -> None:
    with bag.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    counts = summary.statistics.channel_message_counts
    topics = sorted(
        channel.topic
        for channel in summary.channels.values()
        if channel.topic not in NOT_PLAYED and counts.get(channel.id, 0) > 0
    )
    source = messages(bag, topics)
    total = sum(len(payloads) for payloads in source.values())
    print(f"recorder: {total} messages on {len(topics)} topics played by this tree's player into each recorder")
    best: dict[str, str] = dict.fromkeys(trees, "none")
    done: set[str] = set()
    for attempt, rate in enumerate(rates):
        for name, tree in trees.items():
            if name in done:
                continue
            folder = out / f"{name.replace(' ', '_')}_{attempt}_rate_{rate:g}"
            folder.mkdir(parents=True, exist_ok=True)
            recorded, played, caught_up = record_replay(tree, bag, topics, rate, total, folder)
            missing = lost(source, messages(recorded, topics))
            label = "as fast as it plays" if rate == 0 else f"{rate:g}x"
            verdict = "nothing lost" if not missing else f"LOST {sum(missing.values())}: {missing}"
            if caught_up is not None:
                verdict += f"; all in the file {caught_up:.2f} s after the player's exit"
            print(f"  {name:10s} at {label:19s} (player: {played}): {verdict}")
            if missing:
                done.add(name)
            else:
                best[name] = label
    for name, label in best.items():
        print(f"  {name:10s}: highest rate with nothing lost: {label}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--yardstick", type=Path, default=None, help="another checkout to time beside this tree")
    parser.add_argument("--bag", type=Path, default=None, help="a recorded run (default: record a 10 s run)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rates", default="10,15,20,0", help="playback rates for the recorder, ascending")
    parser.add_argument("--skip-recorder", action="store_true")
    parser.add_argument("--skip-rerun", action="store_true")
    parser.add_argument("--keep", type=Path, default=None, help="keep bags and logs in this folder")
    args = parser.parse_args()
    out = args.keep or Path(tempfile.mkdtemp(prefix="bench_bag_tools_"))
    out.mkdir(parents=True, exist_ok=True)
    trees = {"this tree": ROOT, **({"yardstick": args.yardstick.resolve()} if args.yardstick else {})}
    bag = args.bag or record_run(out / "run")
    print(f"bag: {bag} ({bag_seconds(bag):.1f} s); trees: " + ", ".join(f"{k} {v}" for k, v in trees.items()))
    if not args.skip_rerun:
        bench_rerun(trees, bag, args.repeats, out)
    if not args.skip_recorder:
        bench_recorder(trees, bag, [float(rate) for rate in args.rates.split(",")], out)
    print(f"bags and logs in {out}")


if __name__ == "__main__":
    main()
