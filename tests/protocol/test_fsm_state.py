"""The FSM's state as the screen shows it (protocol/fsm_state.py): what the interpreter writes, a reader parses back."""

from protocol.fsm_state import COARSE, DISCRETE, FINE, FINETUNE, IDLE, ROTATION, TRANSLATE, TRANSLATION, FsmState, label, parse


def test_every_state_the_interpreter_shows_parses_back():
    from interpreter.fsm import Mode
    modes = [Mode(s, m, c) for s in (IDLE, TRANSLATE, FINETUNE) for m in (TRANSLATION, ROTATION) for c in (COARSE, FINE)]
    modes += [Mode(DISCRETE, m, FINE) for m in (TRANSLATION, ROTATION)]
    for mode in modes:
        assert parse(mode.label()) == FsmState(mode.state, mode.motion, mode.control), mode
    assert label(FsmState(FINETUNE, ROTATION, FINE)) == "FineTune/fine-rotation"   # seed 002's "Fine Rotation"
    assert label(FsmState(DISCRETE, TRANSLATION, FINE)) == "Discrete/translation"


def test_no_fsm_or_a_garbled_label_is_none():
    assert parse("") is None and parse("Idle") is None and parse("Idle/fine") is None and parse("Discrete/") is None
    assert parse("Hover/fine-translation") is None and parse("Idle/slow-translation") is None
    assert parse("Idle/fine-twist") is None and parse("Discrete/twist") is None
