# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator's stream logic without ROS: pairing measurements with commands, the desired
chunks held (start gate, due weights, replayed history), and which handover record a restart
resumes from.
"""
import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.model.state import OperatorState
from piezo_hysteresis.runtime.command_history import FOREIGN, UNPAIRED, CommandHistory
from piezo_hysteresis.runtime.handover import Handover, record_for_stage
from piezo_hysteresis.runtime.desired_queue import DesiredQueue
from piezo_hysteresis.testing import STRUCTURE

MS = 1_000_000


# ------------------------------------------------------------------ command history
def test_a_measurement_is_paired_with_the_commands_of_its_samples():
    history = CommandHistory(64, tolerance_ns=500 * MS)
    history.store(1000, np.arange(10.0), sent_ns=5_000 * MS)
    history.store(1010, np.arange(10.0, 20.0), sent_ns=5_010 * MS)
    x, why = history.pair(1005, 10, next_command=1020, measured_ns=5_012 * MS)
    assert why == "" and np.array_equal(x, np.arange(5.0, 15.0))


@pytest.mark.parametrize("first, count", [(1015, 10), (1020, 1), (900, 10)])
def test_samples_not_commanded_yet_or_no_longer_on_record_are_unpaired(first, count):
    history = CommandHistory(64, tolerance_ns=0)
    history.store(1000, np.ones(20), sent_ns=1)
    x, why = history.pair(first, count, next_command=1020, measured_ns=0)
    assert x is None and why == UNPAIRED and history.unpaired == 1


def test_a_measurement_older_than_the_command_answers_another_node():
    history = CommandHistory(64, tolerance_ns=500 * MS)
    history.store(0, np.ones(10), sent_ns=10_000 * MS)
    assert history.pair(0, 10, 10, measured_ns=9_600 * MS)[1] == ""           # within the clock tolerance
    x, why = history.pair(0, 10, 10, measured_ns=9_000 * MS)
    assert x is None and why == FOREIGN and history.foreign == 1
    assert history.pair(0, 10, 10, measured_ns=0)[1] == ""                    # an unset stamp is not checked


def test_the_ring_wraps_for_any_sample_index():
    history = CommandHistory(16, tolerance_ns=0)
    first = 2**40 + 13
    history.store(first, np.arange(12.0), sent_ns=1)
    history.store(first + 12, np.arange(12.0, 20.0), sent_ns=1)
    x, why = history.pair(first + 8, 12, next_command=first + 20, measured_ns=0)
    assert why == "" and np.array_equal(x, np.arange(8.0, 20.0))


def test_a_history_without_room_is_refused():
    with pytest.raises(ModelError):
        CommandHistory(0, 0)
    with pytest.raises(ModelError):
        CommandHistory(10, -1)


# ------------------------------------------------------------------ the desired queue
def _queue(wait_s=2.0, weights_delay=10, capacity=10_000, **kwargs) -> DesiredQueue:
    """An open queue (the stage listens), N_k = 100."""
    queue = DesiredQueue(capacity, wait_s, weights_delay, database_size=100, **kwargs)
    queue.open()
    return queue


def _command(queue, now):
    """What leaves the queue now, each noted as commanded (as the compensator's streams do)."""
    out = []
    for first, due in queue.release(now):
        queue.commanded(first)
        out.append((first, due))
    return out


def test_in_real_time_nothing_waits_for_weights():
    queue = _queue(wait_s=0.0)
    queue.commanded(0)
    queue.offer(110, 10, 110)
    assert _command(queue, now=0.0) == [(110, None)]


def test_the_chunk_where_weights_are_due_waits_for_them_and_later_chunks_queue_behind():
    queue = _queue()
    queue.commanded(0)
    queue.offer(100, 10, 100)
    assert _command(queue, now=0.0) == [(100, None)]          # database 0's weights are due at sample 110
    queue.offer(110, 10, 110)
    assert _command(queue, now=0.0) == []
    queue.offer(120, 10, 120)
    assert _command(queue, now=0.5) == [] and queue.waits == 1
    queue.answer(0)
    assert _command(queue, now=0.6) == [(110, None), (120, None)]
    assert not queue.items and queue.released_at == 0.6 and queue.timeouts == 0


def test_a_wait_that_times_out_names_the_database():
    queue = _queue()
    queue.commanded(0)
    queue.offer(210, 10, 210)
    assert _command(queue, now=1.0) == [] and _command(queue, now=2.9) == []
    assert _command(queue, now=3.0) == [(210, 1)] and queue.timeouts == 1 and queue.answered == 1


def test_a_database_this_node_did_not_command_from_its_start_is_not_waited_for():
    queue = _queue()
    queue.commanded(150)                                      # a restart in the middle of database 1
    queue.offer(210, 10, 210)
    assert _command(queue, now=0.0) == [(210, None)]          # database 1 is not this node's
    queue.offer(310, 10, 310)
    assert _command(queue, now=0.0) == []                     # database 2 is
    queue = _queue(weights_delay=-1)
    queue.commanded(0)
    queue.offer(110, 10, 110)
    assert _command(queue, now=0.0) == [(110, None)]          # weights on arrival: never due


def test_the_start_gate_holds_until_opened_and_drops_the_oldest_beyond_its_capacity():
    queue = DesiredQueue(capacity=25, wait_s=2.0, weights_delay=10, database_size=100)
    assert not queue.waiting_for_stage
    for first in range(0, 40, 10):
        queue.offer(first, 10, first)
    assert queue.waiting_for_stage and queue.dropped == 2 and _command(queue, now=0.0) == []
    queue.open()
    assert _command(queue, now=0.0) == [(20, None), (30, None)] and not queue.waiting_for_stage
    for first in range(40, 80, 10):                           # open: nothing is dropped any more
        queue.offer(first, 10, first)
    assert queue.dropped == 2 and [f for f, _ in _command(queue, now=0.0)] == [40, 50, 60, 70]


def test_desired_published_before_the_node_started_is_refused_as_replayed_history():
    queue = _queue(born_ns=10_000 * MS, tolerance_ns=500 * MS)
    assert not queue.offer(0, 10, 0, published_ns=1_000 * MS) and queue.stale == 1
    assert queue.offer(10, 10, 10, published_ns=9_600 * MS)   # within the tolerance: live
    assert queue.offer(20, 10, 20, published_ns=0)            # not stamped: live
    assert [f for f, _ in _command(queue, now=0.0)] == [10, 20]


# ------------------------------------------------------------------ handover choice
def _record(next_sample_index, previous=None):
    structure = STRUCTURE
    return Handover(next_sample_index=next_sample_index, last_command=1.5, state=OperatorState.relaxed(structure),
                    weights=None, weights_database=-1, age_s=0.1, previous=previous)


def test_the_record_matching_the_stage_report_is_resumed():
    found = _record(7140, previous=_record(7130))
    record, note = record_for_stage(found, 7140, 1.5)
    assert record is found and note == ""
    record, note = record_for_stage(found, 7130, 1.5)
    assert record is found.previous and "7130..7139" in note and "never reached the stage" in note


def test_an_earlier_stop_report_is_waited_past_and_an_unknown_one_holds_the_stages_input():
    found = _record(7140, previous=_record(7130))
    assert record_for_stage(found, 3000, 0.0) is None
    record, note = record_for_stage(found, 7200, -2.25)
    assert (record.next_sample_index, record.last_command) == (7140, -2.25) and "no record matches" in note


def test_a_takeover_decides_once_by_the_stages_report_or_after_the_wait():
    from piezo_hysteresis.runtime.handover import Takeover
    found = _record(7140, previous=_record(7130))
    takeover = Takeover(found, wait_s=3.0, now_s=100.0)
    assert takeover.stage_reported(2999, 0.0) is None                  # an earlier stop's report: wait on
    assert takeover.expired(102.9) is None
    record, _ = takeover.stage_reported(7129, 1.5)
    assert record is found.previous and takeover.expired(1e9) is None   # decided
    late = Takeover(found, wait_s=3.0, now_s=100.0)
    record, note = late.expired(103.0)
    assert record is found and "within 3 s" in note and late.stage_reported(7139, 1.5) is None


# ------------------------------------------------------------------ stage holds
def test_the_commands_on_record_are_returned_and_others_are_not():
    history = CommandHistory(64, tolerance_ns=0)
    history.store(1000, np.arange(20.0), sent_ns=1)
    assert np.array_equal(history.commands(1005, 3, next_command=1020), [5.0, 6.0, 7.0])
    assert history.commands(1015, 10, next_command=1020) is None        # not commanded yet
    assert history.commands(900, 10, next_command=1020) is None         # overwritten in the ring


@pytest.mark.parametrize("report_first", [True, False])
def test_a_hold_report_and_the_gap_where_measurements_resume_make_one_hold(report_first):
    from piezo_hysteresis.runtime.stage_holds import StageHolds
    holds = StageHolds()
    events = [lambda: holds.reported(3749, 0.25), lambda: holds.measured_gap(3740, 5210)]
    for event in events if report_first else events[::-1]:
        assert holds.due() is None
        event()
    assert holds.due() == (3750, 0.25, 5210) and holds.followed == 1
    assert holds.due() is None                                          # once


def test_a_report_of_an_earlier_stop_or_a_gap_without_a_hold_is_not_followed():
    from piezo_hysteresis.runtime.stage_holds import StageHolds
    holds = StageHolds()
    holds.reported(3739, 0.25)          # the planner stopped; commands went on at 3740
    holds.measured_gap(6000, 6100)      # measurements lost later
    assert holds.due() is None
    holds.reported(7999, 0.5)           # a hold after that gap: the gap had none
    assert holds.due() is None
    holds.measured_gap(8000, 8500)
    assert holds.due() == (8000, 0.5, 8500)


# ------------------------------------------------------------------ the compensator on its streams
def _streams(**options):
    from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
    from piezo_hysteresis.runtime.compensator_streams import CompensatorStreams
    notes = []
    core = FeedforwardCompensator(STRUCTURE, 2.0, (-5.0, 5.0), 100)
    settings = {"history_samples": 65536, "causality_tolerance_s": 0.5, "weights_wait_s": 0.0, "weights_delay": 100,
                "measurement_timeout_s": 0.5, "max_hold": 60_000, **options}
    return CompensatorStreams(core, log=lambda level, key, text: notes.append((level, key, text)), **settings), notes


def test_measurements_become_databases_of_the_commands_sent_for_them():
    streams, _ = _streams()
    x = [streams.command(first, np.full(10, 1.0), sent_ns=1) for first in range(0, 200, 10)]
    assert streams.command(50, np.full(10, 1.0), sent_ns=1) is None and streams.repeated_chunks == 1
    done = [d for first in range(0, 200, 25) for d in streams.measured(first, np.full(25, 0.9), 0, now_s=first * 1e-3)]
    assert [d.index for d in done] == [0, 1] and streams.databases == 2
    np.testing.assert_array_equal(done[1].x, np.concatenate(x)[100:200])


@pytest.mark.parametrize("timeout, kept", [(0.5, [100]), (0.0, [0, 100])])
def test_a_silence_ends_the_database_unless_the_rule_is_off(timeout, kept):
    streams, notes = _streams(measurement_timeout_s=timeout)
    for first in range(0, 200, 10):
        streams.command(first, np.full(10, 1.0), sent_ns=1)
    now = 0.0
    done = []
    for first in range(0, 200, 10):
        now += 2.0 if first == 60 else 0.01
        done += streams.measured(first, np.full(10, 0.9), 0, now)
    assert [d.first_sample_index for d in done] == kept
    assert streams.sensor_silences == (1 if timeout else 0) and (("silence" in {n[1] for n in notes}) == bool(timeout))


def test_weights_are_taken_once_and_stale_gated_or_invalid_ones_are_not():
    from piezo_hysteresis.testing import random_weights
    streams, notes = _streams(weights_delay=10)
    weights = random_weights(np.random.default_rng(0))
    streams.command(0, np.zeros(10), sent_ns=1)
    streams.weights(1, weights)
    assert streams.accepted_database == 1 and streams.core.queued_weights_at == 210
    streams.weights(0, weights)                          # older: a restarted identifier republishing
    streams.weights(2, None, gated=True)
    streams.weights(3, None, invalid="play_weights: 2 values, expected 5")
    assert (streams.stale_weights, streams.gated_weights, streams.rejected_weights) == (1, 1, 1)
    assert streams.accepted_database == 1 and "expected 5" in streams.last_rejection
    streams.weights(4, None)                             # an answer without weights: refused, said why
    assert streams.rejected_weights == 2 and streams.last_rejection == "the answer carries no weights"
    assert streams.queue.answered == 4 and "2 weight sets rejected" in streams.problems()
    assert [n[1] for n in notes] == ["accepted 1", "stale weights", "gated", "rejected 3", "rejected 4"]


def test_a_held_input_report_and_a_measurement_gap_make_the_inverse_follow():
    streams, notes = _streams()
    for first in range(0, 300, 10):
        streams.command(first, np.linspace(-2.0, 2.0, 10), sent_ns=1)
    streams.measured(0, np.zeros(50), 0, now_s=0.0)
    streams.held_input(49, streams.history.commands(49, 1, 300)[0])
    before = streams.core.operator_state
    streams.measured(250, np.zeros(10), 0, now_s=0.01)
    assert streams.holds.followed == 1 and streams.counters()["holds_followed"] == 1
    assert np.max(np.abs(streams.core.operator_state.creep - before.creep)) > 1e-9
    assert notes[-1][0] == "warning" and "50..249" in notes[-1][2]
