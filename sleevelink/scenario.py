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
fleet published in that span. Errors name the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import deploy
from protocol.yamlfile import YamlFileError, read_yaml


class ScenarioError(ValueError):
    pass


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

    @property
    def duration_s(self) -> float:
        return sum(float(s["duration_s"]) for s in self.operator["timeline"])

    def operator_script(self) -> dict[str, Any]:
        """The sleeve's script: the timeline without the demo's step labels."""
        timeline = [{k: v for k, v in seg.items() if k != "step"} for seg in self.operator["timeline"]]
        return {**self.operator, "timeline": timeline}


def load_scenario(path: str | Path, checks: set[str]) -> Scenario:
    """A scenario file, or the name of one installed in deploy/scenarios/ (``field-day-short``)."""
    path = deploy.find("scenarios", path)
    where = f"scenario {path}"
    try:
        doc = read_yaml(path, "scenario")
    except YamlFileError as e:
        known = ", ".join(deploy.names("scenarios"))
        raise ScenarioError(f"{e} (installed scenarios: {known})" if not path.exists() else str(e)) from None
    if not isinstance(doc, dict):
        raise ScenarioError(f"{where}: expected a map with operator and steps")
    op = doc.get("operator")
    if not isinstance(op, dict) or not isinstance(op.get("timeline"), list) or not op["timeline"]:
        raise ScenarioError(f"{where}: operator.timeline must be a non-empty list of segments")
    spans = _step_spans(where, op["timeline"])
    steps_doc = doc.get("steps")
    if not isinstance(steps_doc, list) or not steps_doc:
        raise ScenarioError(f"{where}: steps must be a non-empty list")
    steps = []
    for i, s in enumerate(steps_doc):
        w = f"{where}: steps[{i}]"
        if not isinstance(s, dict) or "name" not in s or "check" not in s:
            raise ScenarioError(f"{w}: needs name and check")
        if s["check"] not in checks:
            raise ScenarioError(f"{w}.check: {s['check']!r} is not one of {', '.join(sorted(checks))}")
        if s["name"] not in spans:
            raise ScenarioError(f"{w}.name: no timeline segment has step {s['name']!r}")
        start, end = spans[s["name"]]
        params = {k: v for k, v in s.items() if k not in ("name", "check")}
        steps.append(Step(str(s["name"]), str(s["check"]), params, start, end))
    agents = doc.get("agents") or {}
    if not isinstance(agents, dict) or not all(isinstance(v, list) for v in agents.values()):
        raise ScenarioError(f"{where}: agents must map an agent id to a list of arguments")
    settle = doc.get("settle_s", 1.5)
    if isinstance(settle, bool) or not isinstance(settle, (int, float)) or settle < 0:
        raise ScenarioError(f"{where}: settle_s must be seconds >= 0")
    return Scenario(path, str(doc.get("name", path.stem)), op, steps, float(settle),
                    {str(k): [str(x) for x in v] for k, v in agents.items()})


def _step_spans(where: str, timeline: list) -> dict[str, tuple[float, float]]:
    spans: dict[str, tuple[float, float]] = {}
    t, current = 0.0, None
    for i, seg in enumerate(timeline):
        if not isinstance(seg, dict):
            raise ScenarioError(f"{where}: operator.timeline[{i}] must be a map")
        d = seg.get("duration_s")
        if isinstance(d, bool) or not isinstance(d, (int, float)) or d <= 0:
            raise ScenarioError(f"{where}: operator.timeline[{i}].duration_s must be seconds > 0")
        if "step" in seg:
            current = str(seg["step"])
            if current in spans:
                raise ScenarioError(f"{where}: operator.timeline[{i}].step {current!r} appears twice")
            spans[current] = (t, t + d)
        elif current is not None:
            spans[current] = (spans[current][0], t + d)
        t += d
    return spans
