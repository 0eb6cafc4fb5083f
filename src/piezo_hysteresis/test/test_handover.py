# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Restart handover: a compensator that resumes from its predecessor's record commands what the
predecessor would have, and the record survives a kill in the middle of a write.
"""
import numpy as np
import pytest
from conftest import STRUCTURE, random_weights, segments_signal

from piezo_hysteresis import ModelError, paper_structure
from piezo_hysteresis.model.inverse import InverseModel
from piezo_hysteresis.model.operators import creep_step
from piezo_hysteresis.runtime.compensator import FeedforwardCompensator
from piezo_hysteresis.runtime.handover import HandoverWriter, read_handover

LIMITS = (-5.0, 5.0)
Y_D = segments_signal([(3.0, 200, 50), (-2.5, 300, 80), (1.0, 150, 300), (2.0, 100, 40)])


def make():
    return FeedforwardCompensator(STRUCTURE, 2.0, LIMITS, 100, slew_rate=500.0)


def record_of(comp, path):
    writer = HandoverWriter(path, STRUCTURE, "x")
    writer.write(comp.next_sample_index, comp.last_command, comp.operator_state,
                 comp.weights_in_effect, 7)
    return writer


def test_hold_for_is_the_per_sample_recursion_in_closed_form(rng):
    inv = InverseModel(random_weights(rng), x_limits=LIMITS)
    inv.run(Y_D[:400])
    creep = inv.state.creep.reshape(-1).copy()
    x = inv.last_command
    s = STRUCTURE
    for _ in range(5000):
        creep = creep_step(x, creep.reshape(s.n_creep, s.n_eigenvalues), s.creep_thresholds,
                           s.creep_gains).reshape(-1)
    play = inv.state.play
    inv.hold_for(5000)
    np.testing.assert_allclose(inv.state.creep.reshape(-1), creep, rtol=0, atol=1e-12)
    np.testing.assert_allclose(inv.state.play, play, rtol=0, atol=1e-12)
    with pytest.raises(ModelError):
        inv.hold_for(-1)


@pytest.mark.parametrize("gap", [0, 1, 250])
def test_a_resumed_compensator_commands_what_its_predecessor_would_have(rng, tmp_path, gap):
    weights = random_weights(rng)
    first = make()
    first.offer_weights(weights)
    cut = 610
    first.command(Y_D[:cut])
    record_of(first, tmp_path / "x.handover")          # never closed: the process was killed

    handover, why = read_handover(tmp_path / "x.handover", STRUCTURE, "x", max_age_s=60.0)
    assert handover is not None, why
    assert handover.next_sample_index == cut and handover.weights_database == 7
    successor = make()
    assert successor.resume(handover.next_sample_index, handover.state, handover.last_command,
                            handover.weights) is None
    assert successor.compensating

    # Samples cut..cut+gap-1 got no command: the amplifier held its input through them.
    assert first.skip_to(cut + gap) == gap and successor.skip_to(cut + gap) == gap
    expected = first.command(Y_D[cut + gap:])
    resumed = successor.command(Y_D[cut + gap:])
    np.testing.assert_allclose(resumed, expected, rtol=0, atol=1e-9)

    relaxed = make()
    relaxed.offer_weights(weights)
    relaxed.skip_to(cut + gap)
    assert np.max(np.abs(relaxed.command(Y_D[cut + gap:]) - expected)) > 1e-3   # what the handover buys


def test_the_first_resumed_command_is_slew_limited_from_the_held_input(rng, tmp_path):
    first = make()
    first.command(np.full(300, 4.0))                    # holds x = 2 V (nominal gain 2)
    record_of(first, tmp_path / "x.handover")
    handover, _ = read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)
    successor = make()
    successor.resume(handover.next_sample_index, handover.state, handover.last_command)
    x = successor.command(np.array([-4.0]))
    assert x[0] == pytest.approx(2.0 - 0.5)           # 500 V/s at 1 kHz from 2 V, not from 0 V


def test_measurements_of_the_predecessors_samples_go_into_no_database(rng, tmp_path):
    """The stage's measured history, replayed to a restarted compensator, answers commands the
    predecessor sent: none of it is paired into a database (a CI run identified weights from
    such a database, paired with zeros, and tracked 1.2x instead of 100x better than uncompensated).
    """
    first = make()                                      # N_k = 100
    first.command(Y_D[:610])
    record_of(first, tmp_path / "x.handover")
    handover, _ = read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)
    successor = make()
    successor.resume(handover.next_sample_index, handover.state, handover.last_command)
    replayed = successor.record(500, np.zeros(110), np.ones(110))           # database 5, all of it
    assert replayed == [] and successor.repeated_samples == 110
    # Its own samples from the resume point on fill databases from the next boundary (700).
    x = successor.command(Y_D[610:1000])
    databases = successor.record(610, x, np.ones(x.shape[0]))
    assert [(d.index, d.first_sample_index) for d in databases] == [(7, 700), (8, 800), (9, 900)]


def test_a_kill_during_a_write_leaves_the_previous_record(rng, tmp_path, monkeypatch):
    comp = make()
    comp.command(Y_D[:200])
    writer = record_of(comp, tmp_path / "x.handover")
    comp.command(Y_D[200:300])
    # The next write dies after filling half its slot: the header still names the old one.
    slot = writer._views[writer._target]
    slot["next_sample_index"][0] = 300
    slot["play_state"][...] = np.nan
    handover, why = read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)
    assert handover is not None and handover.next_sample_index == 200, why
    writer.write(comp.next_sample_index, comp.last_command, comp.operator_state, None, -1)
    assert read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)[0].next_sample_index == 300


def test_records_that_must_not_be_resumed_are_refused_with_a_reason(rng, tmp_path):
    path = tmp_path / "x.handover"
    assert read_handover(path, STRUCTURE, "x", 60.0) == (None, f"no handover record at {path}")
    comp = make()
    comp.command(Y_D[:100])
    writer = record_of(comp, path)
    cases = {
        "axis 'x', not 'y'": dict(axis="y"),
        "another model structure": dict(structure=paper_structure(5.0, -4.0, 4.0, 1e-3, n_play=6, n_superposition=7,
                                                                   n_creep=4, n_eigenvalues=3)),
        "resume only within": dict(max_age_s=-1.0),
        # Same sizes, output range moved symmetrically: the superposition thresholds differ.
        "superposition_thresholds differ": dict(structure=paper_structure(5.0, -3.0, 3.0, 1e-3, n_play=6,
                                                                          n_superposition=7, n_creep=4,
                                                                          n_eigenvalues=4)),
    }
    for reason, kwargs in cases.items():
        args = dict(structure=STRUCTURE, axis="x", max_age_s=60.0) | kwargs
        handover, why = read_handover(path, **args)
        assert handover is None and reason in why, why
    writer.close()
    handover, why = read_handover(path, STRUCTURE, "x", 60.0)
    assert handover is None and "ended cleanly" in why
    raw = path.read_bytes()
    path.write_bytes(raw[:-8])
    assert "bytes, a record of this model structure is" in read_handover(path, STRUCTURE, "x", 60.0)[1]
    path.write_bytes(b"not a handover record, just long enough to hold a header; " * 2)
    assert "is not a handover record" in read_handover(path, STRUCTURE, "x", 60.0)[1]


def test_resume_only_before_the_first_command_and_from_a_valid_state(rng):
    comp = make()
    state = comp.operator_state
    comp.command(np.zeros(3))
    with pytest.raises(ModelError, match="before the first command"):
        comp.resume(10, state, 0.0)
    with pytest.raises(ModelError, match="outside the command range"):
        make().resume(10, state, 9.0)
    bad = state.copy()
    bad.play[0] = np.nan
    with pytest.raises(ModelError, match="not finite"):
        make().resume(10, bad, 0.0)
    with pytest.raises(ModelError, match="skip back"):
        comp.skip_to(1)


def test_the_record_follows_weight_swaps_and_peek_state_is_the_state(rng, tmp_path):
    comp = make()
    comp.command(Y_D[:150])
    np.testing.assert_allclose(comp.peek_state().play, comp.operator_state.play, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(comp.peek_state().creep, comp.operator_state.creep)
    writer = HandoverWriter(tmp_path / "x.handover", STRUCTURE, "x")
    first, second = random_weights(rng), random_weights(rng)
    for weights, label in ((first, 3), (first, 3), (second, 4), (second, 4), (first, 5)):
        writer.write(comp.next_sample_index, comp.last_command, comp.peek_state(), weights, label)
        handover, _ = read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)
        assert handover.weights_database == label
        np.testing.assert_array_equal(handover.weights.vector, weights.vector)
    writer.write(comp.next_sample_index, comp.last_command, comp.peek_state(), None, -1)
    assert read_handover(tmp_path / "x.handover", STRUCTURE, "x", 60.0)[0].weights is None


def test_the_record_keeps_the_write_before_the_last(rng, tmp_path):
    comp = make()
    path = tmp_path / "x.handover"
    writer = HandoverWriter(path, STRUCTURE, "x")
    comp.command(Y_D[:200])
    writer.write(comp.next_sample_index, comp.last_command, comp.operator_state, None, -1)
    assert read_handover(path, STRUCTURE, "x", 60.0)[0].previous is None     # one write only
    before = (comp.last_command, comp.operator_state.play.copy())
    comp.command(Y_D[200:210])
    writer.write(comp.next_sample_index, comp.last_command, comp.operator_state, None, -1)
    handover, _ = read_handover(path, STRUCTURE, "x", 60.0)
    assert handover.next_sample_index == 210 and handover.previous.next_sample_index == 200
    assert handover.previous.last_command == before[0]
    np.testing.assert_array_equal(handover.previous.state.play, before[1])


def _commanded_through_a_stage_outage(rng, held_from, resumed_at):
    """A compensator commands Y_D; the stage held its input over held_from .. resumed_at - 1."""
    from piezo_hysteresis.runtime.command_history import CommandHistory
    comp = make()
    comp.offer_weights(random_weights(rng))
    history = CommandHistory(4096, tolerance_ns=0)
    for first in range(0, Y_D.shape[0], 10):             # chunks of 10, as the node commands
        history.store(first, comp.command(Y_D[first:first + 10]), sent_ns=1)
    sent = history.commands(0, Y_D.shape[0], comp.next_sample_index)
    received = np.concatenate([sent[:held_from], np.full(resumed_at - held_from, sent[held_from - 1]),
                               sent[resumed_at:]])
    return comp, history, received


def test_after_a_stage_hold_the_inverse_has_the_actuators_memory(rng):
    """The stage restarted (its amplifier held the input through samples 613..899) while the
    compensator went on commanding: after follow_hold its operator state is the one of the
    input the actuator received, to rounding.
    """
    from piezo_hysteresis.model.forward import simulate
    from piezo_hysteresis.model.state import OperatorState
    held_from, resumed_at = 613, 900
    comp, history, received = _commanded_through_a_stage_outage(rng, held_from, resumed_at)
    unfollowed = comp.operator_state
    reason = comp.follow_hold(held_from, received[held_from], resumed_at,
                              lambda first, n: history.commands(first, n, comp.next_sample_index))
    assert reason is None
    _, actuator = simulate(comp.nominal, received, OperatorState.relaxed(STRUCTURE, 0.0))
    np.testing.assert_allclose(comp.operator_state.play, actuator.play, rtol=0, atol=1e-9)
    np.testing.assert_allclose(comp.operator_state.creep, actuator.creep, rtol=0, atol=1e-9)
    assert comp.last_command == received[-1]
    assert np.max(np.abs(unfollowed.creep - actuator.creep)) > 1e-3       # what following buys
    # A database after the hold starts from the actuator's state there (the identifier uses it).
    [database] = comp.record(1000, received[1000:1100], np.zeros(100))
    _, at_1000 = simulate(comp.nominal, received[:1000], OperatorState.relaxed(STRUCTURE, 0.0))
    np.testing.assert_allclose(database.initial_state.creep, at_1000.creep, rtol=0, atol=1e-9)
    np.testing.assert_allclose(database.initial_state.play, at_1000.play, rtol=0, atol=1e-9)


def test_a_hold_that_cannot_be_followed_says_why(rng):
    comp, history, received = _commanded_through_a_stage_outage(rng, 613, 900)
    commands = lambda first, n: history.commands(first, n, comp.next_sample_index)   # noqa: E731
    before = comp.operator_state
    assert "outside the commanded samples" in comp.follow_hold(613, 0.1, 5000, commands)
    assert "no longer on record" in comp.follow_hold(613, 0.1, 900, lambda first, n: None)
    assert comp.follow_hold(700, 0.1, 700, commands) is None                      # nothing was held
    np.testing.assert_array_equal(comp.operator_state.play, before.play)          # and nothing changed
    with pytest.raises(ModelError):
        comp.follow_hold(613, float("nan"), 900, commands)
