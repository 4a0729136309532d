"""The fleet view of `sleevelink status`: sleeves, interpreters, robots, recorders, and what is stale.

A pure function of the status replies, the liveliness tokens and the time, so
it can be tested without Zenoh. ``stale`` lists every agent that needs a
look, with the reason in words:
- alive (liveliness token) but no status reply;
- a status reply without a liveliness token (the agent went away);
- a status older than ``stale_s`` (a reply may carry ``received_s``, the time it arrived);
- an interpreter whose selected robot or sleeve is not alive;
- a recorder that stopped recording (disk full, write error);
- a robot whose e-stop is engaged or whose guard is tripped.
"""

from __future__ import annotations

from typing import Any

GROUPS = {"sleeve": "sleeves", "interpreter": "interpreters", "robot": "robots", "recorder": "recorders"}
STALE_S = 2.0


def _sleeve(st: dict) -> dict:
    return {"model_id": st.get("model_id", ""), "source": st.get("source", ""),
            "decision_rate_hz": st.get("decision_rate_hz"), "calibration": st.get("calibration", "")}


def _interpreter(st: dict) -> dict:
    return {"sleeve": st.get("sleeve", ""), "selected_robot": st.get("selected_robot", ""),
            "command_set": st.get("command_set", ""), "fsm_state": st.get("fsm_state", "")}


def _robot(st: dict) -> dict:
    return {"robot_kind": st.get("robot_kind", ""), "mode": st.get("mode", ""),
            "guard": st.get("guard", ""), "estop": bool(st.get("estop", False))}


def _recorder(st: dict) -> dict:
    return {"file": st.get("file", ""), "recording": bool(st.get("recording", False)),
            "flushed": st.get("flushed", 0), "drops": st.get("drops", 0), "error": st.get("error", "")}


FIELDS = {"sleeve": _sleeve, "interpreter": _interpreter, "robot": _robot, "recorder": _recorder}


def _problems(kind: str, st: dict, alive: set[tuple[str, str]], now_s: float, stale_s: float) -> list[str]:
    out = []
    got = st.get("received_s")
    if isinstance(got, (int, float)) and now_s - got > stale_s:
        out.append(f"status is {now_s - got:.1f} s old")
    if kind == "interpreter":
        robot = st.get("selected_robot")
        if robot and ("robot", robot) not in alive:
            out.append(f"selected robot {robot} is not alive")
        sleeve = st.get("sleeve")
        if sleeve and ("sleeve", sleeve) not in alive:
            out.append(f"sleeve {sleeve} is not alive")
    elif kind == "recorder" and "recording" in st and not st["recording"]:
        out.append(f"not recording: {st.get('error') or 'stopped'}")
    elif kind == "robot":
        if st.get("estop"):
            out.append("e-stop engaged")
        if st.get("guard") not in (None, "", "ok"):
            out.append(f"guard: {st['guard']}")
    return out


def fleet_view(statuses: list[dict], alive: list[tuple[str, str]], now_s: float,
               stale_s: float = STALE_S) -> dict[str, Any]:
    """{"sleeves": [...], "interpreters": [...], "robots": [...], "recorders": [...],
    "others": [...], "stale": [{"kind", "id", "why"}]}; rows sorted by id."""
    alive_set = {(k, i) for k, i in alive}
    by_agent = {(st.get("kind", ""), st.get("id", "")): st for st in statuses if st.get("id")}
    view: dict[str, Any] = {g: [] for g in (*GROUPS.values(), "others")}
    stale: list[dict] = []
    for kind, aid in sorted(alive_set | set(by_agent)):
        st = by_agent.get((kind, aid))
        row = {"kind": kind, "id": aid, "alive": (kind, aid) in alive_set,
               "state": st.get("state", "") if st else "not answering", "host": st.get("host", "") if st else ""}
        if st is None:
            why = ["alive but not answering its status query"]
        else:
            row.update(FIELDS.get(kind, lambda s: {})(st))
            why = _problems(kind, st, alive_set, now_s, stale_s)
            if not row["alive"]:
                why.insert(0, "no liveliness token (gone?)")
        row["stale"] = "; ".join(why)
        if why:
            stale.append({"kind": kind, "id": aid, "why": row["stale"]})
        view[GROUPS.get(kind, "others")].append(row)
    view["stale"] = stale
    return view


def fleet_lines(view: dict[str, Any]) -> list[str]:
    """The view as text, one line per agent, grouped, then what is stale."""
    lines = []
    for group in (*GROUPS.values(), "others"):
        rows = view.get(group) or []
        if not rows:
            continue
        lines.append(f"{group} ({len(rows)}):")
        for r in rows:
            extra = {k: v for k, v in r.items() if k not in ("kind", "id", "alive", "state", "host", "stale")
                     and v not in ("", None)}
            detail = " ".join(f"{k}={v}" for k, v in extra.items())
            lines.append(f"  {r['id']:<12} {r['state']:<14} {detail}".rstrip())
    if view.get("stale"):
        lines.append("stale:")
        lines += [f"  {s['kind']}/{s['id']}: {s['why']}" for s in view["stale"]]
    return lines
