"""The in-process mission engine: determinism, convergence after the silent zone, comms as events."""

from __future__ import annotations

import numpy as np
import pytest

from glider_metrics import metrics
from glider_mission.engine import run_mission, scenario_for_run
from glider_mission.record import COMMS_DTYPE, read_record, record_digest, write_record, evaluations_json
from glider_metrics.series import series_from_arrays
from ocean_env.comms import DropReason, MessageKind
from ocean_env.scenario import default_scenario_path, load_scenario, scenario_from_mapping


def three_glider_default(**mission):
    """The default scenario with 3 gliders (a V apex and its first rank), optionally shorter."""
    mapping = load_scenario(default_scenario_path("default")).to_mapping()
    mapping["formation"]["glider_count"] = 3
    mapping["mission"].update(mission)
    return scenario_from_mapping(mapping)


@pytest.fixture(scope="module")
def full_run():
    scenario = three_glider_default()
    return scenario, run_mission(scenario)


def test_two_runs_give_the_same_record_digest(tmp_path):
    scenario = three_glider_default(duration_s=4000.0)
    first = run_mission(scenario)
    second = run_mission(scenario)
    d1 = record_digest({**first.arrays, "comms/events": first.comms_events}, evaluations_json(first.evaluations))
    d2 = record_digest({**second.arrays, "comms/events": second.comms_events}, evaluations_json(second.evaluations))
    assert d1 == d2
    # The digest covers the trajectories: a different seed (comms loss draws) changes them.
    lossy = scenario_for_run(scenario_from_mapping({**scenario.to_mapping(),
                                                    "comms": {"loss_probability": 0.3}}), seed=7)
    third = run_mission(lossy)
    d3 = record_digest({**third.arrays, "comms/events": third.comms_events}, evaluations_json(third.evaluations))
    assert d3 != d1
    # Written and read back: same digest, same columns.
    path = write_record(tmp_path / "run", first.arrays, first.comms_events, first.evaluations, {"seed": first.seed})
    record = read_record(path)
    assert record.digest == d1
    assert record_digest(record.arrays, record.manifest["evaluations"]) == d1
    np.testing.assert_array_equal(record.arrays["state/x_m"], first.arrays["state/x_m"])


def test_the_formation_converges_after_the_silent_zone(full_run):
    scenario, result = full_run
    series = series_from_arrays(result.arrays, scenario)
    phase = metrics.reconfiguration_phase(series)
    assert phase.zone_entered, "the default track crosses the silent zone"
    err = metrics.formation_error_m(series)
    # During the crossing the followers fall far out of their slots (dormant in the current) ...
    assert err[:phase.start_index].max() > 500.0
    # ... and after it the formation re-forms: every follower within the tolerance (half the
    # smallest slot distance, 283 m) from some time on, to the end, and within 60 m on average over
    # the last 5 h.
    rec = metrics.reconfiguration(series)
    assert rec.reached and rec.time_h is not None
    assert rec.time_h < 20.0
    assert err[rec.index:].max() <= rec.tolerance_m
    assert err[-1800:].mean() < 60.0
    assert np.all(np.isfinite(result.arrays["control/pitch_cmd_rad"]))


def test_every_message_is_an_event_and_the_silent_zone_drops_them(full_run):
    scenario, result = full_run
    events = result.comms_events
    assert events.dtype == COMMS_DTYPE
    n = scenario.formation.glider_count
    steps = result.arrays["control/mode"].shape[0]
    traj = events[events["kind"] == int(MessageKind.TRAJECTORY)]
    # Every step, every glider offers its prediction to every other glider: one event each.
    assert traj.size == steps * n * (n - 1)
    in_zone = result.arrays["state/in_silent_zone"]
    blocked = in_zone[traj["step_index"], traj["source"]] | in_zone[traj["step_index"], traj["destination"]]
    assert blocked.any()
    assert not traj["delivered"][blocked].any()
    assert np.all(traj["reason"][blocked] == int(DropReason.SILENT_ZONE))
    # Loss probability 0 and an 8 km range in the default scenario: everything else arrives.
    assert np.all(traj["delivered"][~blocked] | (traj["reason"][~blocked] == int(DropReason.RANGE)))
    # Reports to and announcements from the evaluator (node index n) are events too.
    assert np.any((events["kind"] == int(MessageKind.REPORT)) & (events["destination"] == n))
    assert np.any((events["kind"] == int(MessageKind.LEADER_ANNOUNCEMENT)) & (events["source"] == n))


def test_followers_use_the_previous_steps_predictions_and_know_their_age(full_run):
    _scenario, result = full_run
    age = result.arrays["control/reference_age_steps"]
    believed = result.arrays["control/believed_leader"]
    followers = believed != np.arange(age.shape[1])[None, :]
    # Outside blackouts a follower uses the prediction of the previous step (age 1), never the
    # current one (age 0): no step depends on the order in which the gliders are computed.
    used = followers & (age >= 0)
    assert age[used].min() >= 1
    assert np.median(age[used]) == 1
    # Step 0: nothing delivered yet (-1: the follower holds its planned offset from the track).
    assert np.all(age[0][followers[0]] == -1)
    # In a blackout the last prediction received keeps being used, with its age.
    assert age.max() > 100


def test_leader_announcements_reach_the_gliders(full_run):
    _scenario, result = full_run
    leader = result.arrays["leader/leader_index"]
    believed = result.arrays["control/believed_leader"]
    # Over the last hour, with every link up, every glider follows the evaluator's leader.
    np.testing.assert_array_equal(believed[-360:], np.repeat(leader[-360:, None], believed.shape[1], axis=1))
    assert result.evaluations[0].trigger.name == "INITIAL"
