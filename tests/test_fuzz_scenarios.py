"""Scenarios generated from the key table: every bound and past it, wrong types, and documents that run.

Every document either runs to a finished result with finite numbers, or is refused (exit 2) with a message that
names the key; never a traceback, never a hang. The enumerated bounds are deterministic; the runs are drawn by
hypothesis with a fixed seed (``derandomize``). ``TETHER_VIZ_FUZZ_LONG=1`` runs twenty times as many.
"""

import json
import math
import os
import subprocess
import sys
import tomllib

import pytest
import tomli_w
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tether_viz import cli
from tether_viz.scenario.case import ScenarioError, from_dict
from tether_viz.scenario.keys import SCHEMA

LONG = os.environ.get("TETHER_VIZ_FUZZ_LONG") == "1"
RUNS = 200 if LONG else 10
"""Generated documents run to the end per session (CI: 10, about a minute on 2 cores; long: 200)."""
RUN_TIMEOUT_S = 180.0
"""The bound on one generated run (a whole ``tether-viz run`` process): the slowest generated case takes about 15 s
on 2 cores; one that takes longer has hung or escaped the resource limits."""

BASE = {"tether": {"length_km": 20.0, "diameter_mm": 1.0}}
"""The smallest valid document: the paper's case."""
NUMERIC = [
    (table, key, spec)
    for table, keys in SCHEMA.items()
    for key, spec in keys.items()
    if spec.kind in (int, float) and not spec.choices
]
WRONG_TYPES = ["1.0", True, [1.0], {"x": 1.0}, "", "\u202e1"]
NON_FINITE = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -(2**70), 2**70]


def _document(table: str, key: str, value) -> dict:
    d = {"tether": dict(BASE["tether"])}
    (d if not table else d.setdefault(table, {}))[key] = value
    return d


def _bound_values(spec) -> list[tuple[object, bool | None]]:
    """(value, must it be accepted?) at and past the key's bounds; None: other keys may refuse it."""
    out = []
    for bound, open_, direction in ((spec.low, spec.low_open, -1), (spec.high, False, 1)):
        if bound is None:
            continue
        past = math.nextafter(bound, direction * math.inf) if spec.kind is float else bound + direction
        inside = math.nextafter(bound, -direction * math.inf) if spec.kind is float else bound - direction
        out += [(spec.kind(past), False), (spec.kind(inside), None)]
        out.append((spec.kind(bound), False if open_ else None))
    return out


VALUES = {
    f"{table}.{key}" if table else key: [
        *_bound_values(spec),
        *((v, False) for v in WRONG_TYPES + NON_FINITE[:3]),
        *((v, None) for v in NON_FINITE[3:]),
    ]
    for table, key, spec in NUMERIC
}
"""Every numeric key's values to try, with whether each must be accepted (True), refused naming the key (False),
or either (None)."""


@pytest.mark.parametrize("dotted", sorted(VALUES))
def test_every_bound_and_past_it(dotted):
    """At a closed bound or just inside: accepted, or refused naming some key (another key's rule, as a release
    state above the orbit); just past a bound, non-finite or of the wrong type: refused, naming this key."""
    table, _, key = dotted.rpartition(".")
    for value, accepted in VALUES[dotted]:
        try:
            from_dict(_document(table, key, value), source="bounds.toml")
        except ScenarioError as err:
            assert str(err).startswith("bounds.toml: ") and err.key, (value, str(err))
            if accepted is False:
                assert err.key == dotted, (value, str(err))
            continue
        assert accepted is not False, f"{dotted} = {value!r} was accepted"


@pytest.mark.parametrize(
    "document, key",
    [
        ({"tether": {"length_km": 20.0, "diameter_mm": 1.0, "lenght_km": 2.0}}, "tether.lenght_km"),
        ({"tether": {"length_km": 20.0, "diameter_mm": 1.0}, "run": {}, "orbt": {}}, "orbt"),
        ({"tether": {"length_km": 20.0, "diameter_mm": float("nan")}}, "tether.diameter_mm"),
        ({"tether": {"length_km": 20.0, "diameter_mm": 1.0}, "name": "x" * 100_000}, "name"),
        ({"tether": {"length_km": 20.0, "diameter_mm": 1.0}, "earth": {"radius_km": 1e400}}, "earth.radius_km"),
    ],
)
def test_the_command_line_refuses_with_exit_2_naming_the_key(tmp_path, capsys, document, key):
    """What a user sees: exit 2 and one line naming the file and the key, no traceback (in-process ``main``)."""
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(document), encoding="utf-8")
    assert cli.main(["run", str(path), "-q", "--no-rrd", "--no-mcap"]) == 2
    err = capsys.readouterr().err
    table, _, name = key.rpartition(".")
    assert str(path) in err and (f"[{table}] {name}" if table else name) in err and "Traceback" not in err


# --- generated documents that run -----------------------------------------------------------------------------


def _between(low: float, high: float, log: bool = False):
    """Numbers from low to high, the ends themselves often."""
    inner = st.floats(low, high) if not log else st.floats(math.log10(low), math.log10(high)).map(lambda x: 10**x)
    return st.one_of(st.sampled_from([low, high]), inner)


@st.composite
def runnable_documents(draw):
    """Documents over the keys' allowed ranges, the run's cost kept bounded (few links, a capped time).

    A third are missions (every number near the paper's case: most reach the air), a third missions with one key
    anywhere in its allowed range, a third with every key anywhere (most stay in orbit or are refused)."""
    mode = draw(st.sampled_from(["mission", "one key wild", "wild"]))
    wild_key = draw(st.integers(0, 19))
    count = iter(range(20))

    def value(typical: tuple[float, float], allowed: tuple[float, float], log: bool = False) -> float:
        wild = mode == "wild" or mode == "one key wild" and next(count) == wild_key
        return draw(_between(*allowed, log=log) if wild else st.floats(*typical))

    tether = {
        "length_km": value((20.0, 60.0), (0.5, 60.0), log=True),
        "diameter_mm": value((0.5, 5.0), (0.05, 100.0), log=True),
        "links": draw(st.integers(0, 8)),
        "drag_points_per_link": draw(st.integers(1, 3)),
        "material": draw(st.sampled_from(SCHEMA["tether"]["material"].choices[:-1])),
        "failure": draw(st.sampled_from(["none", "break"])),
        "skin_friction": value((0.0, 0.05), (0.0, 1.0)),
        "accommodation": value((0.5, 1.0), (0.0, 1.0)),
        "initial_temperature_K": value((150.0, 400.0), (1.0, 5000.0), log=True),
    }
    if draw(st.booleans()):
        tether["capsule_end_diameter_mm"] = value((0.5, 5.0), (0.05, 100.0), log=True)
    doc = {
        "name": draw(st.text(st.characters(exclude_categories=("Cc", "Cs")), min_size=1, max_size=12)),
        "tether": tether,
        "capsule": {
            "mass_kg": value((1000.0, 10000.0), (1.0, 1e5), log=True),
            "diameter_m": value((1.0, 4.0), (0.1, 100.0), log=True),
            "drag_scale": value((0.5, 2.0), (0.01, 10.0), log=True),
        },
        "station": {"mass_kg": value((5000.0, 50000.0), (1.0, 1e6), log=True)},
        "orbit": {"altitude_km": value((190.0, 230.0), (120.0, 2000.0))},
        "earth": {
            "shape": draw(st.sampled_from(["sphere", "wgs84"])),
            "rotation_rad_s": value((7e-5, 7.5e-5), (-0.01, 0.01)),
        },
        "release": {
            "swing_start_deg": value((40.0, 60.0), (1.0, 90.0)),
            "cut_angle_deg": value((-5.0, 5.0), (-45.0, 45.0)),
        },
        "atmosphere": {
            "model": draw(st.sampled_from(["us1976", "none", "us1976", "nrlmsis2.1"])),
            "density_scale": value((0.5, 2.0), (0.01, 100.0), log=True),
        },
        "run": {
            "end_altitude_km": value((20.0, 60.0), (0.0, 100.0)),
            "max_time_s": value((6000.0, 10000.0), (1.0, 10000.0)),
            "output_step_s": value((1.0, 10.0), (0.5, 1000.0), log=True),
            "rtol": value((1e-9, 1e-6), (1e-10, 1e-3), log=True),
            "method": draw(st.sampled_from(["RK45", "DOP853", "LSODA"])),
        },
    }
    if draw(st.booleans()):
        doc["tether"]["cut_altitude_km"] = value((60.0, 150.0), (0.0, 300.0))
    event(mode)
    return doc


def _numbers(value):
    """Every number in a JSON value."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, (int, float)):
        return [value]
    items = value.values() if isinstance(value, dict) else value
    return [x for item in items for x in _numbers(item)]


UNBOUNDED = {"min_tether_safety_factor", "min_tether_hot_safety_factor"}
"""Summary keys that are +inf by definition when nothing loads the line (docs/summary.md)."""


@settings(
    max_examples=RUNS,
    deadline=None,
    derandomize=not LONG,
    database=None,
    suppress_health_check=list(HealthCheck),
)
@given(runnable_documents())
def test_generated_documents_run_to_a_finished_result_or_are_refused(tmp_path_factory, document):
    path = tmp_path_factory.mktemp("fuzz") / "generated.toml"
    path.write_bytes(tomli_w.dumps(document).encode())
    proc = subprocess.run(
        [sys.executable, "-m", "tether_viz", "run", str(path), "-q", "--json", "--no-rrd", "--no-mcap"],
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S,
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    if proc.returncode == 2:  # refused: the message names the file and a key
        assert str(path) in proc.stderr and ("[" in proc.stderr or "name" in proc.stderr), proc.stderr
        event("refused")
        return
    assert proc.returncode in (0, 3), proc.stderr  # 3: the integrator failed, which the summary says
    summary = json.loads(proc.stdout)
    event(f"stop: {summary['stop_reason']}")
    for key, value in summary.items():
        numbers = _numbers(value)
        assert all(math.isfinite(x) or key in UNBOUNDED and x == math.inf for x in numbers), (key, value)
    assert tomllib.loads(path.read_text(encoding="utf-8")) == document
