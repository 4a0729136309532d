"""The FSM's state as seed 002 §2.3.3's screen shows it, the ``fsm_state`` of InterpreterState.

"Visual feedback: a simple interface ... display[s] the camera feedback and the current state of
the FSM, including Fine Translation, Fine Rotation, Coarse Translation, and Coarse Rotation,
ensuring that the operator can accurately monitor the system status." The interpreter writes the
state with ``label`` and whoever shows or reads it (a viewer, the simulated operator) parses it
with ``parse``: "FineTune/fine-rotation" (the state, then the control and motion modes), or
"Discrete/translation" for the comparison methods without the FSM (one state, no control mode).
"""

from __future__ import annotations

from dataclasses import dataclass

IDLE, TRANSLATE, ROTATE, FINETUNE = "Idle", "Translate", "Rotate", "FineTune"
DISCRETE = "Discrete"  # the one state of the comparison methods without the FSM
TRANSLATION, ROTATION = "translation", "rotation"  # the motion modes
COARSE, FINE = "coarse", "fine"                    # the control modes
STATES = (IDLE, TRANSLATE, ROTATE, FINETUNE, DISCRETE)
MOTIONS = (TRANSLATION, ROTATION)
CONTROLS = (COARSE, FINE)


@dataclass(frozen=True)
class FsmState:
    state: str      # Idle, Translate, Rotate, FineTune, or Discrete
    motion: str     # translation or rotation
    control: str    # coarse or fine (FINE for Discrete: one step per decision)


def label(s: FsmState) -> str:
    return f"{DISCRETE}/{s.motion}" if s.state == DISCRETE else f"{s.state}/{s.control}-{s.motion}"


def parse(text: str) -> FsmState | None:
    """The state a label shows; None for an empty one (no FSM on that command set) or one with a
    state or mode this module does not name."""
    state, _, modes = text.partition("/")
    control, _, motion = (FINE, "", modes) if state == DISCRETE else modes.partition("-")
    known = state in STATES and motion in MOTIONS and control in CONTROLS
    return FsmState(state, motion, control) if known else None
