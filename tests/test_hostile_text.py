"""Hostile text in scenario, study, dispersion and design files and on the command line: what the text rules refuse
(exit 2, naming the file and the key, nothing raw on the terminal), and what they let through shown as text at every
output: default file names inside their folder, the recordings' metadata holding it as data, CZML (JSON, its
description escaped for HTML), figures drawn, the offline HTML in Chromium (no payload runs, the text is on the page)
and the CZML in CesiumJS."""

import contextlib
import doctest
import functools
import html.parser
import http.server
import io
import json
import os
import re
import threading
import tomllib
from pathlib import Path

import pytest
import tomli_w

from tether_viz.cli import main
from tether_viz.scenario.case import ScenarioError, from_dict
from tether_viz.scenario.text import MAX_NAME_CHARS, file_stem, text_problem

ALLOWED = {
    "script element": "<script>window.__pwned=1</script>",
    "title end": "</title><script>window.__pwned=1</script>",
    "onerror handler": '<img src=x onerror="window.__pwned=1">',
    "onerror unquoted": "<img src=x onerror=window.__pwned=1>",
    "string break-out": '"; alert(1); //',
    "script end": "</script><script>window.__pwned=1</script>",
    "comment in a script": "<!--<script>",
    "parent folders": "../../x",
    "absolute path": "/abs/path",
    "dot dot": "..",
    "mathtext": r"$\frac{a$",
    "other scripts": "名前 ✓ عربي",
}
"""Payloads the text rules let through: every output must show them as text."""

REFUSED = {
    "window title (OSC)": ("name", "\x1b]0;pwned\x07", "a control character (U+001B)"),
    "clear screen (CSI)": ("name", "\x1b[2J", "a control character (U+001B)"),
    "C1 CSI": ("name", "a\x9b2J", "a control character (U+009B)"),
    "bell in a description": ("description", "ring\x07", "a control character (U+0007)"),
    "NUL": ("name", "a\x00b", "a control character (U+0000)"),
    "newline in a name": ("name", "a\nb", "a control character (U+000A)"),
    "right-to-left override": ("name", "invoice\u202eexe.txt", "a bidirectional control (U+202E)"),
    "line separator": ("description", "a\u2028b", "a line separator (U+2028)"),
    "100 000 characters": ("name", "x" * 100_000, "100,000 characters long; the limit is 200"),
    "long description": ("description", "y" * 10_001, "10,001 characters long; the limit is 10,000"),
}
"""Payloads the text rules refuse: (key, value, what the message says)."""

CONTROL = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
"""What must never reach the terminal raw (newline, carriage return and tab may)."""

NAME = " ".join(
    ALLOWED[k] for k in ("title end", "onerror handler", "onerror unquoted", "string break-out", "parent folders")
)
NAME += " " + ALLOWED["absolute path"] + " " + ALLOWED["mathtext"]
DESCRIPTION = "\n".join([ALLOWED["script end"], ALLOWED["comment in a script"], "\t" + ALLOWED["other scripts"]])
LAYER = ALLOWED["onerror handler"]

QUICK = {
    "tether": {"length_km": 20.0, "diameter_mm": 1.0, "links": 0},
    "release": {"altitude_km": 160.0, "speed_m_s": 7800.0, "flight_path_angle_deg": -1.0},
    "run": {"end_altitude_km": 150.0, "output_step_s": 2.0},
}
"""A bare capsule released at 160 km, down to 150 km: 38 samples in about a second."""


def _layers(first: str) -> list:
    return [
        {"material": first, "thickness_mm": 10.0, "conductivity_W_mK": 4.3, "diffusivity_m2_s": 3.5e-6},
        {"material": "Al </script>", "thickness_mm": 5.0, "conductivity_W_mK": 167.4, "diffusivity_m2_s": 70.6e-6},
    ]


def _cli(*argv, cwd=None) -> tuple[int, str, str]:
    """``tether-viz ARGV`` in this process (in ``cwd``): (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    here = Path.cwd()
    try:
        if cwd:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in argv])
            except SystemExit as stop:  # argparse's errors
                code = stop.code
    finally:
        os.chdir(here)
    return code, out.getvalue(), err.getvalue()


def _files(folder: Path) -> list[Path]:
    return sorted(p.resolve() for p in folder.rglob("*") if p.is_file())


def _inside(path: Path, folder: Path) -> bool:
    return path.resolve().is_relative_to(folder.resolve())


def test_the_rules_and_the_terminal_escapes_keep_their_examples():
    from tether_viz.cli import terminal
    from tether_viz.graphics import labels
    from tether_viz.scenario import text

    for module in (text, terminal, labels):
        assert doctest.testmod(module).failed == 0


@pytest.mark.parametrize("payload", ALLOWED.values(), ids=ALLOWED.keys())
def test_an_allowed_payload_makes_a_file_name_inside_its_folder(payload, tmp_path):
    assert text_problem(payload) == ""
    for suffix in (".mcap", "_trial12.toml", ""):
        path = tmp_path / "recordings" / f"{file_stem(payload)}{suffix}"
        assert path.resolve().parent == (tmp_path / "recordings").resolve(), path
        assert not path.name.startswith(".")


def test_a_file_stem_fits_a_file_name():
    """A name of 200 four-byte characters makes a stem of at most 200 bytes, cut between characters."""
    stem = file_stem("𝔸" * MAX_NAME_CHARS)
    assert stem == "𝔸" * 50 and len(stem.encode()) == 200


@pytest.mark.parametrize("key, value, why", REFUSED.values(), ids=REFUSED.keys())
def test_a_refused_payload_is_exit_2_naming_the_file_and_the_key(key, value, why, tmp_path):
    path = tmp_path / "hostile.toml"
    path.write_text(tomli_w.dumps({key: value, **QUICK}), encoding="utf-8")
    code, out, err = _cli("run", path, "-q", "--no-rrd", "--no-mcap")
    assert code == 2 and out == ""
    assert err.startswith(f"tether-viz: error: {path}: {key}: ") and why in err, err[:300]
    assert not CONTROL.search(err) and "Traceback" not in err and len(err) < 400
    with pytest.raises(ScenarioError) as caught:
        from_dict({key: value, **QUICK})
    assert caught.value.key == key


def test_a_layer_name_follows_the_same_rules(tmp_path):
    path = tmp_path / "hostile.toml"
    path.write_text(tomli_w.dumps({**QUICK, "heat_shield": {"layers": _layers("RCC\x1b[2J")}}), encoding="utf-8")
    code, _, err = _cli("run", path, "-q", "--no-rrd", "--no-mcap")
    assert code == 2 and f"{path}: [heat_shield.layers[0]] material: holds a control character (U+001B)" in err


def test_a_raw_nul_byte_is_not_toml_and_the_message_names_its_key(tmp_path):
    path = tmp_path / "nul.toml"
    path.write_bytes(b'[tether]\nlength_km = 20.0\ndiameter_mm = 1.0\n[heat_shield]\nemissivity = "\x00"\n')
    code, _, err = _cli("run", path, "-q", "--no-rrd", "--no-mcap")
    assert code == 2 and f"{path}: [heat_shield] emissivity: is not valid TOML" in err
    assert "\\x00" in err and not CONTROL.search(err) and "Traceback" not in err


def test_a_name_taken_from_a_hostile_file_stem_is_refused(tmp_path):
    path = tmp_path / "run\x1b]0;pwned\x07.toml"
    path.write_text(tomli_w.dumps(QUICK), encoding="utf-8")
    code, _, err = _cli("run", path, "-q", "--no-rrd", "--no-mcap")
    assert code == 2 and ": name: missing, and the file's stem 'run\\x1b]0;pwned\\x07'" in err
    assert "give a name" in err and not CONTROL.search(err)


@pytest.mark.parametrize(
    "argv, shown",
    [
        (["run", "x\x1b]0;pwned\x07.toml", "--no-rrd", "--no-mcap"], "x\\x1b]0;pwned\\x07.toml: no such scenario file"),
        (["run", "--\x1b[2J"], "unrecognized arguments: --\\x1b[2J"),
        (["check", "none\x1b[2J\u202e.mcap", "--expect", "t > 0"], "none\\x1b[2J\\u202e.mcap: no such file"),
    ],
    ids=["a file name", "an option", "an override in a recording's name"],
)
def test_what_the_command_line_echoes_is_shown_escaped(argv, shown):
    code, out, err = _cli(*argv)
    assert code == 2 and shown in err and not CONTROL.search(out + err), err


def test_an_unknown_key_with_an_escape_is_shown_escaped(tmp_path):
    path = tmp_path / "key.toml"
    path.write_text('"\\u001b[2J" = 1\n', encoding="utf-8")
    code, _, err = _cli("run", path, "-q", "--no-rrd", "--no-mcap")
    assert code == 2 and f"{path}: \\x1b[2J: unknown key" in err and not CONTROL.search(err)


@pytest.mark.parametrize("command", ["study", "disperse", "design"])
@pytest.mark.parametrize("key, value", [("name", "\x1b[2J"), ("name", 7), ("description", "a\u202eb")])
def test_a_study_file_follows_the_same_rules(command, key, value, tmp_path):
    path = tmp_path / f"{command}.toml"
    path.write_text(tomli_w.dumps({key: value, "base": "base.toml"}), encoding="utf-8")
    code, _, err = _cli(command, path, "-q")
    assert code == 2 and f"{path}: {key}: " in err and not CONTROL.search(err) and "Traceback" not in err, err


# ---------------------------------------------------------------------------------- a run with a hostile name


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """`tether-viz run` of QUICK named NAME, described DESCRIPTION, its first layer named LAYER, recordings at their
    default paths: (folder, exit code, stdout, stderr, recordings)."""
    folder = tmp_path_factory.mktemp("hostile")
    doc = {"name": NAME, "description": DESCRIPTION, **QUICK, "heat_shield": {"layers": _layers(LAYER)}}
    (folder / "hostile.toml").write_text(tomli_w.dumps(doc), encoding="utf-8")
    code, out, err = _cli("run", "hostile.toml", cwd=folder)
    return folder, code, out, err, sorted((folder / "recordings").iterdir())


@pytest.fixture(scope="module")
def result(recorded):
    from tether_viz.record.readback import load

    return load(recorded[4][0])


@pytest.mark.xdist_group("hostile_text")
def test_the_recordings_stay_in_their_folder_and_the_terminal_shows_the_name(recorded):
    folder, code, out, err, files = recorded
    assert code == 0, err
    assert _files(folder) == sorted([(folder / "hostile.toml").resolve(), *files])
    assert [f.suffix for f in files] == [".mcap", ".rrd"] and all(_inside(f, folder / "recordings") for f in files)
    assert NAME in out  # the summary's scenario row
    assert not CONTROL.search(out + err) and "\r" in err  # the progress bar redraws its line


@pytest.mark.xdist_group("hostile_text")
def test_the_recordings_hold_the_text_as_data(recorded):
    from tether_viz.record.readback import load_recording

    for path in recorded[4]:
        rec = load_recording(path)
        sc = rec.result.scenario
        assert rec.metadata["scenario_name"] == NAME, path
        assert (sc.name, sc.description, sc.layers[0].material) == (NAME, DESCRIPTION, LAYER)
        assert json.loads(rec.metadata["scenario_values_json"])["description"] == DESCRIPTION


class _Elements(html.parser.HTMLParser):
    """The start tags and the text of an HTML fragment."""

    def __init__(self, fragment: str):
        super().__init__()
        self.tags, self.text = [], ""
        self.feed(fragment)

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)

    def handle_data(self, data):
        self.text += data


@pytest.mark.xdist_group("hostile_text")
def test_the_czml_is_json_with_the_description_escaped_for_html(result, tmp_path):
    from tether_viz.view.czml import write_czml

    doc = json.loads(write_czml(result, tmp_path / "run.czml").read_text(encoding="utf-8"))[0]
    assert doc["name"] == NAME  # plain text in Cesium: the data source's name
    shown = _Elements(doc["description"])  # Cesium's info box shows it as HTML
    assert set(shown.tags) == {"p"} and shown.text.startswith(DESCRIPTION)


STUDIES = {
    "study": ("studies", {"sweep": {"tether.diameter_mm": [1.0]}, "equivalents": False}),
    "disperse": (
        "dispersions",
        {
            "samples": 2,
            "seed": 1,
            "inputs": {"atmosphere.density_scale": {"distribution": "normal", "mean": 1.0, "std": 0.1}},
        },
    ),
    "design": (
        "designs",
        {
            "trials": 2,
            "population": 2,
            "variables": {"tether.diameter_mm": {"low": 0.5, "high": 2.0}},
            "objectives": {"tether_mass_kg": "minimize"},
        },
    ),
}
"""Each study command: the folder under recordings/ it writes to by default, and a small file for it."""


@pytest.mark.parametrize("command", STUDIES)
def test_a_hostile_study_name_keeps_its_outputs_in_their_folder(command, tmp_path):
    """A study, a dispersion and a design named with payloads (run with the progress bars): every output under
    recordings/KIND/STEM/ (a design's front scenarios in its front/, runnable), figures drawn with the name in the
    title ("$" as a dollar, not mathtext), nothing raw on the terminal."""
    kind, doc = STUDIES[command]
    base = {"name": "base", **QUICK, "run": {**QUICK["run"], "output_step_s": 10.0}}
    (tmp_path / "base.toml").write_text(tomli_w.dumps(base), encoding="utf-8")
    name = f"{ALLOWED['parent folders']} {ALLOWED['mathtext']} {ALLOWED['script element']}"
    path = tmp_path / f"{command}.toml"
    path.write_text(tomli_w.dumps({"name": name, "base": "base.toml", **doc}), encoding="utf-8")
    code, out, err = _cli(command, path.name, "--workers", "1", cwd=tmp_path)
    assert code == 0 and not CONTROL.search(out + err), err
    folder = (tmp_path / "recordings" / kind / file_stem(name)).resolve()
    made = _files(tmp_path)
    assert [p.name for p in made if not _inside(p, folder)] == ["base.toml", path.name]
    figures = [p for p in made if p.suffix == ".png"]
    assert figures and all(p.read_bytes().startswith(b"\x89PNG") for p in figures)
    fronts = [p for p in made if p.parent.name == "front"]
    assert bool(fronts) == (command == "design")
    for front in fronts:
        assert front.parent == folder / "front"
        assert from_dict(tomllib.loads(front.read_text()), source=str(front)).name.startswith(f"{name}_trial")


# ---------------------------------------------------------------------------------------------- in a browser


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_offline_html_shows_the_payloads_as_text(browser, result, tmp_path):
    """Chromium (offline, from disk) opens the export: no payload runs (``window.__pwned`` unset, no dialog, no image
    from the name), and the name and the layer names are on the page as text."""
    from tether_viz.view.export import export_html

    ctx = browser.new_context(offline=True, viewport={"width": 1000, "height": 680})
    page = ctx.new_page()
    dialogs, errors = [], []
    page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(export_html(result, tmp_path / "run.html", duration_s=2.0).as_uri())
        page.locator("#tv-panel h3").wait_for(state="attached", timeout=30000)  # the panel's script has run
        got = page.evaluate(
            """() => ({pwned: typeof window.__pwned, head: document.querySelector("#tv-panel h3").textContent,
            titles: [...document.querySelectorAll("title")].map(t => t.textContent),
            images: document.images.length,
            panel: document.querySelector("#tv-panel").innerText})"""
        )
    finally:
        ctx.close()
    assert got["pwned"] == "undefined" and not dialogs and not errors, (got["pwned"], dialogs, errors)
    assert got["head"] == f"tether_viz — {NAME}" and f"tether_viz — {NAME}" in got["titles"]
    assert got["images"] == 0
    assert f"0.0–10.0 mm {LAYER}; 10.0–15.0 mm Al </script>" in got["panel"]


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_cesium_loads_the_czml_and_its_description_stays_text(browser, result, tmp_path):
    """CesiumJS loads the CZML with the name as the data source's name; the description put into the page as HTML
    (as Cesium's info box does) makes paragraphs only, holds the payloads as text and runs none of them."""
    from test_czml import CESIUM_DIR, _Quiet

    from tether_viz.view.czml import write_czml

    if not (CESIUM_DIR / "Cesium.js").exists():
        if os.environ.get("CI"):
            pytest.fail(f"CesiumJS ({CESIUM_DIR}) is missing but CI is set")
        pytest.skip(f"no CesiumJS build at {CESIUM_DIR} (npm pack cesium; set CESIUM_DIR)")
    write_czml(result, tmp_path / "run.czml")
    (tmp_path / "Cesium").symlink_to(CESIUM_DIR, target_is_directory=True)
    (tmp_path / "index.html").write_text(
        '<!doctype html><meta charset="utf-8"><script src="Cesium/Cesium.js"></script>'
    )
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(tmp_path)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    origin = f"http://127.0.0.1:{server.server_port}"
    try:
        page = browser.new_page()
        page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(origin) else route.abort())
        dialogs = []
        page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
        page.goto(f"{origin}/index.html")
        got = page.evaluate(
            """async () => {
            const ds = await Cesium.CzmlDataSource.load("run.czml");
            const packets = await (await fetch("run.czml")).json();
            const box = document.createElement("div");
            box.innerHTML = packets[0].description;
            document.body.appendChild(box);
            await new Promise(r => setTimeout(r, 300));  // an image's onerror would have fired by now
            return {name: ds.name, entities: ds.entities.values.length, pwned: typeof window.__pwned,
                    tags: [...box.querySelectorAll("*")].map(e => e.tagName), text: box.textContent}; }"""
        )
        page.close()
    finally:
        server.shutdown()
    assert got["name"] == NAME and got["entities"] >= 1
    assert got["pwned"] == "undefined" and not dialogs
    assert set(got["tags"]) == {"P"} and got["text"].startswith(DESCRIPTION)
