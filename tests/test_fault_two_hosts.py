"""Two hosts: the simulator, comms channel, leader and recorder in one network namespace, the
controllers in another, joined by a veth pair (issue 8, items 8 and 9).

Discovery SUBNET, UDPv4 only (FASTDDS_BUILTIN_TRANSPORTS=UDPv4: Fast DDS 2.14, the PyPI wheels'
version, creates no shared-memory transport, which must not be used across namespaces: /dev/shm
is shared by them). Every node is started with run_node.sh under ``ip netns exec``. The
namespaces, the veth pair and every process are removed in a finally, whatever happens.
Needs root (ip netns); skipped otherwise. Marked ``fault``: run with test.sh --system.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from testing_helpers import REPO, mission_progress, wait_for

SCRIPTS = REPO / "bringup_scripts"
STATE_COLUMNS = ("state/x_m", "state/y_m", "state/heading_rad", "state/speed_mps", "state/depth_m",
                 "state/energy_j")

pytestmark = [pytest.mark.fault,
              pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                 reason="needs root and iproute2 (ip netns)")]


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20, check=check)


class TwoHosts:
    """Namespaces ``<tag>a`` (10.213.<octet>.1) and ``<tag>b`` (10.213.<octet>.2) joined by a veth pair.

    The pair is created inside the namespaces (nothing appears in the host's namespace) and
    ``lo`` is brought up in each (a participant talks to itself and its neighbours over it)."""

    def __init__(self, tag: str, octet: int) -> None:
        self.ns_a, self.ns_b = f"{tag}a", f"{tag}b"
        self.dev_a, self.dev_b = f"{tag}va", f"{tag}vb"
        self.addr_a, self.addr_b = f"10.213.{octet}.1", f"10.213.{octet}.2"

    def __enter__(self) -> "TwoHosts":
        try:
            for ns in (self.ns_a, self.ns_b):
                _ip("netns", "add", ns)
            _ip("-n", self.ns_a, "link", "add", self.dev_a, "type", "veth", "peer", "name", self.dev_b,
                "netns", self.ns_b)
            for ns, dev, addr in ((self.ns_a, self.dev_a, self.addr_a), (self.ns_b, self.dev_b, self.addr_b)):
                _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
                _ip("-n", ns, "link", "set", dev, "up")
                _ip("-n", ns, "link", "set", "lo", "up")
            # A participant created before its interface is up never uses it (Fast DDS reads the
            # interfaces once): wait for the carrier on both ends (measured: a probe started at
            # once never matched, one started after the link was up always did).
            end = time.monotonic() + 20
            while not all("state UP" in _ip("-n", ns, "link", "show", "dev", dev).stdout
                          for ns, dev in ((self.ns_a, self.dev_a), (self.ns_b, self.dev_b))):
                if time.monotonic() > end:
                    raise RuntimeError(f"the veth pair {self.dev_a}/{self.dev_b} did not come up in 20 s")
                time.sleep(0.05)
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.remove()

    def remove(self) -> None:
        # Deleting a namespace deletes its end of the pair, and with it the other end.
        for ns in (self.ns_a, self.ns_b):
            _ip("netns", "del", ns, check=False)

    def exec_prefix(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def nft(self, ns: str, *rule: str) -> subprocess.CompletedProcess:
        return subprocess.run(["ip", "netns", "exec", ns, "nft", *rule], capture_output=True, text=True,
                              timeout=20, check=True)


def _scenario(tmp_path: pathlib.Path, loss: float = 0.3, start_x_m: float = -700.0):
    """3 gliders starting before the silent zone, a lossy channel; the run directory's two files,
    written as mission_launcher writes them."""
    from glider_dmpc.mission_file import controller_mission_mapping, dump_controller_mission
    from ocean_env.scenario import default_scenario_path, dump_scenario, load_scenario, scenario_from_mapping

    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    mapping["track"]["start_x_m"] = start_x_m
    mapping["comms"]["loss_probability"] = loss
    scenario = scenario_from_mapping(mapping)
    out = tmp_path / "run"
    (out / "logs").mkdir(parents=True)
    (out / "scenario.yaml").write_text(dump_scenario(scenario), encoding="utf-8")
    (out / "controller_mission.yaml").write_text(dump_controller_mission(controller_mission_mapping(scenario)),
                                                 encoding="utf-8")
    return scenario, out


def _two_host_env(env: dict[str, str]) -> dict[str, str]:
    env = dict(env)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    env.pop("ROS_STATIC_PEERS", None)
    return env


@contextlib.contextmanager
def _mission_on_two_hosts(hosts: TwoHosts, scenario, out: pathlib.Path, env: dict[str, str], steps: int,
                          deadline_s: float = 20.0, controller_command=None):
    """Start recorder, comms, leader, simulator in namespace a and one controller per glider in b,
    with run_node.sh; yields {name: Popen}; kills whatever is left on the way out.
    ``controller_command(run_node_args)`` replaces the controllers' command line (experiments)."""
    from glider_mission.mission_launcher import _recorder_params

    params = out / "recorder_params.yaml"
    params.write_text(_recorder_params(scenario, out / "bag"), encoding="utf-8")
    run_node = ["bash", str(SCRIPTS / "run_node.sh")]
    scen = ["--scenario", str(out / "scenario.yaml")]
    nodes = [("recorder", hosts.ns_a, ["recorder", "--ros-args", "--params-file", str(params)]),
             ("comms", hosts.ns_a, ["comms", *scen]),
             ("leader", hosts.ns_a, ["leader", *scen])]
    nodes += [(f"controller_{g}", hosts.ns_b, ["controller", "--glider-id", str(g), "--mission",
                                               str(out / "controller_mission.yaml")])
              for g in range(1, scenario.formation.glider_count + 1)]
    nodes.append(("simulator", hosts.ns_a, ["simulator", *scen, "--output-dir", str(out), "--ros-args",
                                            "-p", f"steps:={steps}", "-p", f"command_deadline_s:={float(deadline_s)}",
                                            "-p", "startup_timeout_s:=90.0", "-p", "expect_recorder:=true"]))
    nodes = [(name, ns, (controller_command(args) if controller_command and name.startswith("controller_")
                         else run_node + args)) for name, ns, args in nodes]
    procs: dict[str, subprocess.Popen] = {}
    try:
        for name, ns, args in nodes:
            with open(out / "logs" / f"{name}.log", "wb") as log:
                procs[name] = subprocess.Popen(hosts.exec_prefix(ns) + args, env=env, stdout=log,
                                               stderr=subprocess.STDOUT, start_new_session=True)
        yield procs
    finally:
        # The simulator first (done or not), then the others by SIGINT (the recorder closes its bag),
        # SIGKILL of the process group after 10 s.
        for name in ["simulator"] + [n for n in procs if n != "simulator"]:
            p = procs[name]
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGINT)
        end = time.monotonic() + 10
        for p in procs.values():
            try:
                p.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)


def _shared_memory_mapped(procs: dict) -> dict[str, list[str]]:
    """Per node, the /dev/shm files its process has mapped (Fast DDS's SHM transport maps its
    segments and port files there). Other runs on the machine may create such files at the same
    time, so the nodes' own mappings are looked at, not the directory."""
    found = {}
    for name, p in procs.items():
        try:
            maps = pathlib.Path(f"/proc/{p.pid}/maps").read_text()
        except OSError:
            continue
        found[name] = sorted({line.split()[-1] for line in maps.splitlines() if "/dev/shm/" in line and "fastrtps" in line})
    return found


def _load_log(out: pathlib.Path) -> dict:
    with np.load(out / "simulator_log.npz") as data:
        return {k: data[k] for k in data.files}


def _domain_octet(env: dict[str, str]) -> int:
    return 1 + int(env["ROS_DOMAIN_ID"]) % 250


def test_two_hosts_fly_the_in_process_engine_trajectories(own_domain_env, tmp_path):
    from glider_bag.reader import bag_info
    from glider_mission.engine import run_mission

    steps = 200
    scenario, out = _scenario(tmp_path)
    env = _two_host_env(own_domain_env)
    t0 = time.monotonic()
    with TwoHosts(f"g2h{os.getpid() % 10000}", _domain_octet(own_domain_env)) as hosts:
        with _mission_on_two_hosts(hosts, scenario, out, env, steps) as procs:
            wait_for(lambda: mission_progress(out) >= 20 or procs["simulator"].poll() is not None, 180,
                     "the mission to reach step 20")
            # No node maps a shared-memory segment: UDPv4 only.
            shm_mapped = _shared_memory_mapped(procs)
            wait_for(lambda: procs["simulator"].poll() is not None, 300, "the simulator to finish")
        wall = time.monotonic() - t0
        assert procs["simulator"].returncode == 0, (out / "logs" / "simulator.log").read_text()
    assert len(shm_mapped) == len(procs) and not any(shm_mapped.values()), shm_mapped
    log = _load_log(out)
    ref = run_mission(scenario, steps=steps)
    diff = max(float(np.max(np.abs(ref.arrays[c] - log[c]))) for c in STATE_COLUMNS)
    print(f"\ntwo hosts, {steps} steps, 3 gliders: largest difference from the in-process engine {diff:.3g}; "
          f"wall {wall:.1f} s; deadline misses {int(log['sim/deadline_missed'].sum())}; dormant substitutions "
          f"{int(log['control/dormant_substituted'].sum())}")
    assert diff <= 1e-9
    assert not log["sim/deadline_missed"].any() and not log["control/dormant_substituted"].any()
    counts = bag_info(out / "bag").topic_counts
    for g in (1, 2, 3):
        assert counts[f"/glider_{g}/control_command"] == steps  # the recorder (namespace a) heard namespace b
        assert counts[f"/glider_{g}/inbox"] == steps


def test_a_partition_shorter_than_the_lease_only_stalls_the_lockstep(own_domain_env, tmp_path):
    """Link down for 1 s (under the 2 s liveliness lease): nobody is declared lost, the lockstep
    waits, DDS's reliable retransmission delivers what the cut held up, and the trajectories are
    still the in-process engine's."""
    from glider_mission.engine import run_mission

    steps, cut_at, down_s = 300, 100, 1.0
    scenario, out = _scenario(tmp_path)
    env = _two_host_env(own_domain_env)
    with TwoHosts(f"g2s{os.getpid() % 10000}", _domain_octet(own_domain_env)) as hosts:
        with _mission_on_two_hosts(hosts, scenario, out, env, steps) as procs:
            wait_for(lambda: mission_progress(out) >= cut_at or procs["simulator"].poll() is not None, 180,
                     f"the mission to reach step {cut_at}")
            _ip("-n", hosts.ns_b, "link", "set", hosts.dev_b, "down")
            down_step, t_down = mission_progress(out), time.monotonic()
            time.sleep(down_s)
            stalled_at = mission_progress(out)
            _ip("-n", hosts.ns_b, "link", "set", hosts.dev_b, "up")
            t_up = time.monotonic()
            wait_for(lambda: mission_progress(out) > stalled_at + 1 or procs["simulator"].poll() is not None, 60,
                     "the lockstep to go on after the link came back")
            resumed_s = time.monotonic() - t_up
            wait_for(lambda: procs["simulator"].poll() is not None, 300, "the simulator to finish")
        assert procs["simulator"].returncode == 0, (out / "logs" / "simulator.log").read_text()
    log = _load_log(out)
    ref = run_mission(scenario, steps=steps)
    diff = max(float(np.max(np.abs(ref.arrays[c] - log[c]))) for c in STATE_COLUMNS)
    print(f"\nshort partition: link down {t_up - t_down:.2f} s from step {down_step}, progress when it came back "
          f"{stalled_at}, lockstep moving again {resumed_s:.2f} s after; liveliness events "
          f"{log['sim/liveliness_events'].tolist()}; deadline misses {int(log['sim/deadline_missed'].sum())}; "
          f"dormant {int(log['control/dormant_substituted'].sum())}; largest difference from the engine {diff:.3g}")
    assert stalled_at - down_step <= 2  # the lockstep waited (a step in flight may complete)
    assert log["sim/liveliness_events"].size == 0
    assert not log["control/dormant_substituted"].any() and not log["sim/deadline_missed"].any()
    assert diff <= 1e-9


def test_a_partition_is_survived_and_the_formation_reconverges(own_domain_env, tmp_path):
    _long_partition(own_domain_env, tmp_path)


def _long_partition(own_domain_env, tmp_path, controller_command=None, down_s: float = 8.0) -> dict:
    """The link goes down for 8 s mid-mission, then up: every controller is declared not alive
    (liveliness lease 2 s), the simulator goes on with dormant commands, the controllers return
    (resynchronised from the transient-local history), the mission completes and the formation
    error comes back to the reference's."""
    from glider_mission.engine import run_mission
    from glider_metrics.metrics import default_tolerance_m, formation_error_m
    from glider_metrics.series import series_from_arrays, series_from_simulator_log

    steps, cut_at = 1200, 100
    scenario, out = _scenario(tmp_path, loss=0.0, start_x_m=0.0)
    env = _two_host_env(own_domain_env)
    with TwoHosts(f"g2p{os.getpid() % 10000}", _domain_octet(own_domain_env)) as hosts:
        with _mission_on_two_hosts(hosts, scenario, out, env, steps, controller_command=controller_command) as procs:
            wait_for(lambda: mission_progress(out) >= cut_at or procs["simulator"].poll() is not None, 180,
                     f"the mission to reach step {cut_at}")
            _ip("-n", hosts.ns_b, "link", "set", hosts.dev_b, "down")
            down_step, t_down = mission_progress(out), time.monotonic()
            time.sleep(down_s)
            _ip("-n", hosts.ns_b, "link", "set", hosts.dev_b, "up")
            up_step, t_up = mission_progress(out), time.monotonic()
            wait_for(lambda: procs["simulator"].poll() is not None, 400, "the simulator to finish")
            others = {n: p.poll() for n, p in procs.items() if n != "simulator"}
        assert procs["simulator"].returncode == 0, (out / "logs" / "simulator.log").read_text()
    assert all(code in (None, 0) for code in others.values()), others  # no node died of the partition
    log = _load_log(out)
    events = [tuple(int(v) for v in e) for e in log["sim/liveliness_events"].tolist()]
    substituted = log["control/dormant_substituted"]
    misses = int(log["sim/deadline_missed"].sum())
    series = series_from_simulator_log(log, scenario)
    err = formation_error_m(series)
    ref_series = series_from_arrays(run_mission(scenario, steps=steps).arrays, scenario)
    ref_err = formation_error_m(ref_series)
    last_dormant = int(np.nonzero(substituted.any(axis=1))[0].max()) if substituted.any() else -1
    summary = {"link_down_s": round(t_up - t_down, 2), "steps_at_down": down_step, "steps_at_up": up_step,
               "liveliness_events": events, "deadline_misses": misses,
               "dormant_substitutions_per_glider": substituted.sum(axis=0).tolist(),
               "last_dormant_step": last_dormant,
               "max_formation_error_m": float(err.max()), "final_formation_error_m": err[-1].tolist(),
               "tolerance_m": default_tolerance_m(series),
               "reference_final_formation_error_m": ref_err[-1].tolist(),
               "final_position_difference_from_reference_m": float(np.max(np.abs(
                   series.positions_m[-1] - ref_series.positions_m[-1])))}
    print("\npartition:", json.dumps(summary))
    # Every controller was lost and came back, each exactly once.
    for i in range(3):
        mine = [alive for _k, g, alive in events if g == i]
        assert mine == [0, 1], events
    assert substituted.any() and last_dormant < steps - 50  # dormant during the cut only
    assert float(err[-1].max()) < default_tolerance_m(series)
    return summary


def _drop_udp(hosts: TwoHosts, loss_percent: int) -> None:
    """Drop every UDP datagram leaving either namespace over the veth pair with probability
    loss_percent % (nftables numgen random, inside the test's namespaces only)."""
    for ns, dev in ((hosts.ns_a, hosts.dev_a), (hosts.ns_b, hosts.dev_b)):
        hosts.nft(ns, "add", "table", "inet", "gliderloss")
        hosts.nft(ns, "add", "chain", "inet", "gliderloss", "out",
                  "{ type filter hook output priority 0; policy accept; }")
        hosts.nft(ns, "add", "rule", "inet", "gliderloss", "out", "oifname", dev, "meta", "l4proto", "udp",
                  "numgen", "random", "mod", "100", "<", str(loss_percent), "counter", "drop")
        hosts.nft(ns, "add", "rule", "inet", "gliderloss", "out", "oifname", dev, "meta", "l4proto", "udp",
                  "counter", "accept")


def _drop_counters(hosts: TwoHosts) -> tuple[int, int]:
    """(dropped, total) datagrams counted by the rules of _drop_udp, both namespaces."""
    dropped = passed = 0
    for ns in (hosts.ns_a, hosts.ns_b):
        listing = hosts.nft(ns, "list", "table", "inet", "gliderloss").stdout
        packets = [int(line.split("counter packets")[1].split()[0]) for line in listing.splitlines()
                   if "counter packets" in line]
        dropped, passed = dropped + packets[0], passed + packets[1]
    return dropped, dropped + passed


def _probe_loss(hosts: TwoHosts, env: dict[str, str], count: int = 1000) -> dict:
    """The injected loss as a best-effort DDS stream sees it, namespace a to b (tests/support/loss_probe.py)."""
    probe = [sys.executable, "-P", str(REPO / "tests" / "support" / "loss_probe.py")]
    receiver = subprocess.Popen(hosts.exec_prefix(hosts.ns_b) + probe + ["receive", "--count", str(count)],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sender = subprocess.run(hosts.exec_prefix(hosts.ns_a) + probe + ["send", "--count", str(count)],
                                env=env, capture_output=True, text=True, timeout=300)
        out, err = receiver.communicate(timeout=300)
        assert sender.returncode == 0, f"sender: {sender.stderr[-2000:]}\nreceiver: {err[-2000:]}"
    finally:
        if receiver.poll() is None:
            receiver.kill()
            receiver.wait(timeout=10)
    assert receiver.returncode == 0, err
    result = json.loads(out.strip().splitlines()[-1])
    result["loss_percent"] = 100.0 * (1 - result["distinct"] / count)
    return result


def lossy_link_env(env: dict[str, str]) -> dict[str, str]:
    """What run_mission.sh --lossy-link sets, for nodes started by hand (docs/ros.md, "Lossy links")."""
    from glider_mission.mission_launcher import LOSSY_LINK_LEASE_S, LOSSY_LINK_PROFILE, PROFILES_ENV

    return dict(env, **{PROFILES_ENV: str(REPO / LOSSY_LINK_PROFILE), "GLIDER_LIVELINESS_LEASE_S": str(LOSSY_LINK_LEASE_S)})


def _step_indexes(bag: pathlib.Path, topics: list[str]) -> dict[str, list[int]]:
    from glider_bag.reader import iter_messages

    found: dict[str, list[int]] = {t: [] for t in topics}
    for m in iter_messages(bag, topics=topics, decode=True):
        found[m.topic].append(int(m.decoded.step_index))
    return found


@pytest.mark.skipif(shutil.which("nft") is None, reason="needs nftables (apt-get install nftables)")
@pytest.mark.parametrize("loss_percent", [10, 30, 50])
def test_random_packet_loss_between_the_hosts(own_domain_env, tmp_path, loss_percent):
    """Every UDP datagram between the namespaces is dropped with probability loss_percent %; the
    nodes run as run_mission.sh --lossy-link runs them (Fast DDS profile with 50 ms heartbeats, a
    10 s liveliness lease). First a best-effort probe confirms the injected loss; then a 100-step
    mission: no lockstep step lost or duplicated (every fix, inbox and state of every glider
    recorded exactly once per step), what reached the comms channel and the recorder from the
    other host measured, trajectories and formation error against the in-process engine."""
    from glider_mission.engine import run_mission
    from glider_metrics.metrics import formation_error_m
    from glider_metrics.series import series_from_arrays, series_from_simulator_log

    steps, gliders = 100, 3
    scenario, out = _scenario(tmp_path)
    env = lossy_link_env(_two_host_env(own_domain_env))
    with TwoHosts(f"g2l{os.getpid() % 10000}", _domain_octet(own_domain_env)) as hosts:
        _drop_udp(hosts, loss_percent)
        probe = _probe_loss(hosts, env)
        probe_counts = _drop_counters(hosts)
        t0 = time.monotonic()
        with _mission_on_two_hosts(hosts, scenario, out, env, steps, deadline_s=20.0) as procs:
            wait_for(lambda: procs["simulator"].poll() is not None, 900, "the simulator to finish")
        wall = time.monotonic() - t0
        dropped, total = (a - b for a, b in zip(_drop_counters(hosts), probe_counts))
        assert procs["simulator"].returncode == 0, (out / "logs" / "simulator.log").read_text()
    log = _load_log(out)
    ref = run_mission(scenario, steps=steps)
    diff = max(float(np.max(np.abs(ref.arrays[c] - log[c]))) for c in STATE_COLUMNS)
    events = log["sim/liveliness_events"].tolist()
    dormant = int(log["control/dormant_substituted"].sum())
    misses = int(log["sim/deadline_missed"].sum())
    per_step = [f"/glider_{g}/{t}" for g in range(1, gliders + 1) for t in ("navigation_fix", "inbox")]
    from_b = [f"/glider_{g}/{t}" for g in range(1, gliders + 1) for t in ("predicted_trajectory", "control_command")]
    indexes = _step_indexes(out / "bag", per_step + from_b)
    err = formation_error_m(series_from_simulator_log(log, scenario))
    ref_err = formation_error_m(series_from_arrays(ref.arrays, scenario))
    from glider_bag.reader import bag_info

    stats = json.loads(bag_info(out / "bag").custom_data["recorder_stats"])
    figures = {
        "loss_percent": loss_percent, "probe_best_effort_loss_percent": round(probe["loss_percent"], 1),
        "probe_duplicates": probe["duplicates"],
        "mission_datagrams_dropped_percent": round(100 * dropped / max(1, total), 1), "datagrams": total,
        "wall_s": round(wall, 1), "s_per_step": round(wall / steps, 2), "liveliness_events": events,
        "deadline_misses": misses, "dormant_substitutions": dormant,
        "trajectories_recorded_per_glider": [len(set(indexes[f"/glider_{g}/predicted_trajectory"]))
                                             for g in range(1, gliders + 1)],
        "commands_recorded_per_glider": [len(set(indexes[f"/glider_{g}/control_command"]))
                                         for g in range(1, gliders + 1)],
        "recorder_lost_total": stats["lost_total"],
        "fixes_resent": sum(len(indexes[t]) - steps for t in per_step if t.endswith("/navigation_fix")),
        "max_formation_error_m": round(float(err.max()), 2), "reference_max_formation_error_m": round(float(ref_err.max()), 2),
        "final_formation_error_m": [round(float(v), 2) for v in err[-1]],
        "largest_difference_from_engine": float(f"{diff:.3g}")}
    print(f"\npacket loss figures: {json.dumps(figures)}")
    assert abs(probe["loss_percent"] - loss_percent) < 7, probe
    assert abs(100 * dropped / total - loss_percent) < 5
    # No lockstep step lost or duplicated: the simulator logged each step once; every glider's
    # inbox (the comms channel routes a step once) holds each step exactly once, in order; its
    # fixes hold each step, in order, some more than once: the simulator re-sends an unanswered
    # step's messages after RESEND_INTERVAL_S, doubling (receivers key on the step index); a step took
    # longer than that on the lossy link. Counted, not hidden.
    assert log["sim/deadline_missed"].shape[0] == steps
    for topic in per_step:
        if topic.endswith("/inbox"):
            assert indexes[topic] == list(range(steps)), (topic, indexes[topic][:10])
        else:
            assert sorted(set(indexes[topic])) == list(range(steps)), topic
            assert indexes[topic] == sorted(indexes[topic]), f"{topic}: a step re-opened after a later one"
    for topic in from_b:
        assert len(indexes[topic]) == len(set(indexes[topic])), f"{topic}: a step recorded twice"
    if dormant == 0:
        # Every command applied (a deadline missed only for the comms channel's acknowledgement
        # substitutes nothing): the run is the engine's.
        assert diff <= 1e-9
    if not misses:
        assert figures["trajectories_recorded_per_glider"] == [steps] * gliders
    # A lease that ran out on the lossy link is recorded as an event; every glider that lost
    # its lease has it back by the end (its last event is "alive"). It costs dormant steps only
    # if a deadline passed meanwhile: seen at 50 % (2026-12-16): glider 2 lost at step 0 and
    # back at step 1 during discovery, its commands all in time, 0 dormant steps, the run the
    # engine's.
    last_state = {}
    for _k, g, alive in events:
        last_state[int(g)] = int(alive)
    assert all(alive == 1 for alive in last_state.values()), events
