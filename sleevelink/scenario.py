"""Demo scenarios: the operator's script plus the steps it must achieve.

A scenario is YAML (format in docs/demo.md)::

    name: field-day
    settle_s: 1.5                  # time after a step's last segment before it is judged
    agents:                        # extra arguments per agent id (optional)
      rover2: [--start, bridge]
    operator:                      # the simulated sleeve's operator script
      vocabulary: biosleeve16
      calibration: {seconds_per_gesture: 6, gestures: all}
      timeline:
        - {step: select rover 1, gesture: point, duration_s: 1.0, forearm: [0, 75, 0]}
        - {gesture: rest, duration_s: 0.5}
    steps:
      - {name: select rover 1, check: selected, robot: rover1}

Segments carry an optional ``step``: a step spans its segments (and the
segments after them that carry no step of their own) and is judged on what the
fleet published in that span. The fields are declared once, as the Structs
below (the operator section is the sleeve's script, sleeve_edge.sources.script);
errors read ``file:line: field: problem``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import msgspec

import deploy
from protocol.schema import Float, ListOf, Name, Str
from protocol.yamlfile import convert, read
from sleeve_edge.sources.script import ScriptDoc, SegmentDoc
from sleeve_edge.sources.script import parse as parse_script


class ScenarioError(ValueError):
    pass


class SegmentStep(SegmentDoc, forbid_unknown_fields=True):
    """A script segment that may open a step of the demo."""

    step: Name() | None = None


class OperatorDoc(ScriptDoc, forbid_unknown_fields=True, kw_only=True):
    timeline: ListOf(SegmentStep, 100_000, 1)


class StepDoc(msgspec.Struct):
    """A step: its name (a timeline ``step``), its check, and the check's own parameters."""

    name: Name()
    check: Name()


class ClosedLoopDoc(msgspec.Struct, forbid_unknown_fields=True):
    """One closed-loop trial after the scripted run (sleevelink/experiment.py): a simulated
    operator who watches the robot and reacts, instead of a fixed script."""

    experiment: Name()
    method: Name()
    emg: Str(4096) = "sim"
    seed: int = 0


class ScenarioDoc(msgspec.Struct, forbid_unknown_fields=True):
    operator: OperatorDoc
    steps: ListOf(StepDoc, 1000, 1)
    name: Name() | None = None
    settle_s: Float(0.0, 3600.0) = 1.5
    agents: dict[Name(), ListOf(Union[Str(4096), int, float, bool], 256)] = {}
    closed_loop: ClosedLoopDoc | None = None


@dataclass
class Step:
    name: str
    check: str
    params: dict[str, Any]
    start_s: float = 0.0   # offset into the timeline
    end_s: float = 0.0


@dataclass
class Scenario:
    path: Path
    name: str
    operator: dict[str, Any]
    steps: list[Step]
    settle_s: float
    agent_args: dict[str, list[str]] = field(default_factory=dict)
    closed_loop: ClosedLoopDoc | None = None

    @property
    def duration_s(self) -> float:
        return sum(float(s["duration_s"]) for s in self.operator["timeline"])

    def gesture_spans(self) -> list[tuple[float, float, str]]:
        """(start_s, end_s, gesture) of every timeline segment; a segment without a
        gesture holds the one before."""
        out, t, gesture = [], 0.0, "rest"
        for seg in self.operator["timeline"]:
            gesture = str(seg.get("gesture", gesture))
            d = float(seg["duration_s"])
            out.append((t, t + d, gesture))
            t += d
        return out

    def operator_script(self) -> dict[str, Any]:
        """The sleeve's script: the timeline without the demo's step labels."""
        timeline = [{k: v for k, v in seg.items() if k != "step"} for seg in self.operator["timeline"]]
        return {**self.operator, "timeline": timeline}


def load_scenario(path: str | Path, checks: set[str], closed_loops: dict[str, tuple[str, ...]] | None = None) -> Scenario:
    """A scenario file, or the name of one installed in deploy/scenarios/ (``field-day-short``);
    ``closed_loops``: the experiments a ``closed_loop`` may name, each with its methods."""
    path = deploy.find("scenarios", path)
    try:
        raw, where = read(path, "scenario", ScenarioError)
    except ScenarioError as e:
        if path.exists():
            raise
        raise ScenarioError(f"{e} (installed scenarios: {', '.join(deploy.names('scenarios'))})") from None
    doc = convert(raw, ScenarioDoc, where)
    parse_script(raw["operator"], where.at("operator"), OperatorDoc)  # gestures of its vocabulary
    spans = _step_spans(doc.operator.timeline, where)
    steps = []
    for i, (s, s_raw) in enumerate(zip(doc.steps, raw["steps"])):
        if s.check not in checks:
            raise where.error(["steps", i, "check"], f"{s.check!r} is not one of {', '.join(sorted(checks))}")
        if s.name not in spans:
            raise where.error(["steps", i, "name"], f"no timeline segment has step {s.name!r}")
        start, end = spans[s.name]
        params = {k: v for k, v in s_raw.items() if k not in ("name", "check")}
        steps.append(Step(s.name, s.check, params, start, end))
    loop = doc.closed_loop
    if loop is not None and closed_loops is not None:
        if loop.experiment not in closed_loops:
            raise where.error(["closed_loop", "experiment"],
                              f"{loop.experiment!r} is not one of {', '.join(sorted(closed_loops))}")
        if loop.method not in closed_loops[loop.experiment]:
            raise where.error(["closed_loop", "method"], f"{loop.method!r} is not one of "
                              f"{', '.join(closed_loops[loop.experiment])} ({loop.experiment})")
    return Scenario(path, doc.name or path.stem, raw["operator"], steps, doc.settle_s,
                    {k: [str(x) for x in v] for k, v in doc.agents.items()}, loop)


def _step_spans(timeline: list[SegmentStep], where) -> dict[str, tuple[float, float]]:
    spans: dict[str, tuple[float, float]] = {}
    t, current = 0.0, None
    for i, seg in enumerate(timeline):
        d = seg.duration_s
        if seg.step is not None:
            current = seg.step
            if current in spans:
                raise where.error(["operator", "timeline", i, "step"], f"{current!r} appears twice")
            spans[current] = (t, t + d)
        elif current is not None:
            spans[current] = (spans[current][0], t + d)
        t += d
    return spans
