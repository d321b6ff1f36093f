"""`sea log info`: what a run log holds: how it ended, any damage (tools.logs.scan) and what it
cost, its channels, the loop's statistics, the progress, its events and the steering commands."""

from __future__ import annotations

import json
from collections import Counter, defaultdict

from sim.world.progress import describe, measure, wave_period
from sim.world.robots import ROBOTS

from ..daemon.loop import ENDINGS
from ..daemon.stats import LoopStats
from ..logs.reader import checked_log, is_finished, read_messages, read_metadata
from ..logs.scan import Damage, count_messages
from .errors import EXIT_OK, EXIT_USAGE


def summarise(path: str) -> dict:
    """What `sea log info` shows; its loop statistics are the daemon summary's, from the same
    records (tools.daemon.loop.LoopStats). Damage (tools.logs.scan) is read past and listed."""
    counts: Counter = Counter()
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    events, loop, world_t, com = [], [], [], []
    commands, damage = [], []
    for topic, t, msg in read_messages(checked_log(path), decode={"/events", "/loop", "/world",
                                                               "/command"}, damage=damage):
        counts[topic] += 1
        if topic == "/command":
            commands.append({"t": round(t, 4), **msg})
        first.setdefault(topic, t)
        last[topic] = t
        if topic == "/events":
            events.append({"t": round(t, 4), **msg})
        elif topic == "/loop":
            loop.append(msg)
        elif topic == "/world" and msg.get("phase", "run") == "run":  # control, as the
            world_t.append(t)  # daemon's summary counts it (not the ramp-out)
            com.append(msg["com"])
    start = min(first.values(), default=0.0)
    end = max(last.values(), default=0.0)
    duration = end - start
    stats = {k: (round(v, 1) if isinstance(v, float) else v)
             for k, v in LoopStats.replay(loop).summary().items()}
    meta = read_metadata(path)
    start_ns = int(meta.get("time", {}).get("start_ns", 0))
    written = count_messages(path)
    return {
        "file": str(path), "finished": is_finished(path), "duration_s": round(duration, 4),
        "ended_by": next((e["kind"] for e in reversed(events) if e["kind"] in RUN_ENDINGS), None),
        "damage": [damage_row(d, start_ns) for d in damage],
        "messages_lost": None if written is None else written - sum(counts.values()),
        "channels": {topic: {"messages": counts[topic], "rate_hz": round(
            counts[topic] / duration, 2) if duration > 0 else None} for topic in sorted(counts)},
        "loop": stats, "events": events, "commands": commands,
        "metadata": meta,
        "progress": log_progress(world_t, com, meta.get("run", {})),
    }


RUN_ENDINGS = (*ENDINGS, "setup")  # the loop's, and the session's when it never started


def damage_row(d: Damage, start_ns: int) -> dict:
    """A damaged span for people and JSON: bytes, chunks, messages, and the run's times (s)."""
    def run_s(ns):
        return None if ns is None else round((ns - start_ns) / 1e9, 3)
    lo, hi = (d.first_ns, d.last_ns) if d.first_ns is not None else (d.after_ns, d.before_ns)
    return {"bytes": [d.start, d.end], "why": d.why, "chunks": d.chunks, "messages": d.messages,
            "from_s": run_s(lo), "to_s": run_s(hi)}


def _state(s: dict) -> str:
    """How the log ended: finished by its writer, and whether the run wrote its ending."""
    if s["finished"]:
        state = "finished" if s["ended_by"] else ("finished, but the run ended without a stop "
                                                  "record (killed?)")
    else:
        state = "UNFINISHED (read up to its last complete chunk" + \
            ("" if s["ended_by"] else "; the run ended without a stop record: killed?") + ")"
    return f"{s['file']}: {state}, {s['duration_s']:.2f} s"


def damage_text(d: dict) -> str:
    """One damaged span (a `damage_row`) in words: bytes, chunks, messages, the run's times."""
    chunks = "chunks unknown" if d["chunks"] is None else \
        f"{d['chunks']} chunk{'s' * (d['chunks'] != 1)}"
    messages = "messages unknown" if d["messages"] is None else f"{d['messages']} messages"
    when = "" if d["from_s"] is None and d["to_s"] is None else \
        f", {_at(d['from_s'], 'the start')} to {_at(d['to_s'], 'the end')} of the run"
    return f"bytes {d['bytes'][0]} to {d['bytes'][1]} ({chunks}, {messages}{when}): {d['why']}"


def _damage_lines(s: dict) -> list[str]:
    if not s["damage"]:
        return []
    lost = "" if s["messages_lost"] is None else \
        f"; the file's summary counts {s['messages_lost']} messages not read"
    return [f"  DAMAGED: {damage_text(d)}" for d in s["damage"]] + [
        f"  the rest was read{lost}; `sea log recover {s['file']} -o FILE.mcap` keeps every "
        "good chunk"]


def _at(t: float | None, otherwise: str) -> str:
    return otherwise if t is None else f"{t:.2f} s"


def _loop_line(lp: dict) -> str:
    """The loop's statistics; a lockstep run has no lateness (it waits for nothing)."""
    ex = lp["execution_us_p50"]
    line = f"  loop: {lp['cycles']} cycles"
    if ex is not None:
        line += f", execution p50/p99 {ex:.0f}/{lp['execution_us_p99']:.0f} us"
    if lp["lateness_us_p50"] is not None:
        line += f", lateness p50/p99 {lp['lateness_us_p50']:.0f}/{lp['lateness_us_p99']:.0f} us"
    return line + f", overruns {lp['overruns']}, missing feedback {lp['missing_feedback']}"


def _command_lines(commands: list[dict], every: bool) -> list[str]:
    """Each steering command (with --events), or what they were: counts, and each parameter's
    range over those taken."""
    if every:
        lines = []
        for c in commands:
            said = " ".join(f"{k}={v}" for k, v in (c["params"] or {}).items()) \
                if isinstance(c["params"], dict) else repr(c["params"])
            lines.append(f"  {c['t']:9.3f} s  command {'taken  ' if c['accepted'] else 'REFUSED'} "
                         f"{said}" + (f": {c['reason']}" if c["reason"] else ""))
        return lines
    if not commands:
        return []
    taken = [c for c in commands if c["accepted"]]
    values: dict[str, list] = defaultdict(list)
    for c in taken:
        for k, v in (c["params"] if isinstance(c["params"], dict) else {}).items():
            values[k].append(v)
    ranges = ", ".join(_range(k, v) for k, v in sorted(values.items()))
    line = (f"  commands: {len(commands)} from {commands[0]['t']:.2f} to {commands[-1]['t']:.2f} "
            f"s, {len(taken)} taken, {len(commands) - len(taken)} refused"
            + (f"; {ranges}" if ranges else "") + " (each with --events)")
    return [line]


def _range(name: str, v: list) -> str:
    numbers = [x for x in v if isinstance(x, (int, float)) and not isinstance(x, bool)]
    if len(numbers) == len(v):
        return f"{name} {min(numbers):.4g} to {max(numbers):.4g} ({len(v)})"
    return f"{name} ({len(v)})"


def log_progress(t: list, com: list, run: dict) -> dict | None:
    """sim.world.progress's figures from the logged centre of mass (the daemon's summary computes
    the same from the simulator's samples), or None without a world or a travelling wave."""
    period = wave_period(float(run.get("omega", 0.0)))
    if not com or period is None or run.get("robot") not in ROBOTS:
        return None
    return measure(t, com, period, start=float(run.get("ramp", 0.0)),
                   body_length=ROBOTS[run["robot"]].body_length).as_dict()


def cmd_info(args) -> int:
    """Exit 2 when the log is damaged: what is lost is named, and the rest is still shown."""
    s = summarise(args.file)
    code = EXIT_USAGE if s["damage"] else EXIT_OK
    if args.json:
        print(json.dumps(s, indent=2))
        return code
    print(_state(s))
    for line in _damage_lines(s):
        print(line)
    run = s["metadata"].get("run", {})
    if run:
        print(f"  run: {run.get('controller')} on {run.get('robot')} via {run.get('bus')}, "
              f"{s['metadata'].get('clock', {}).get('mode', run.get('mode'))} at "
              f"{run.get('rate')} Hz, version {run.get('version')}")
    for topic, c in s["channels"].items():
        print(f"  {topic:10s} {c['messages']:8d} messages  {c['rate_hz'] or 0:8.1f} Hz")
    if s["loop"]["cycles"]:
        print(_loop_line(s["loop"]))
    if s["progress"]:
        print("  " + describe(s["progress"]))
    for e in s["events"]:
        print(f"  {e['t']:9.3f} s  {e['level']:7s} {e['kind']}: {e['text']}")
    for line in _command_lines(s["commands"], args.events):
        print(line)
    return code
