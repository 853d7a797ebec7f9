"""The seeing-it commands: `m2v2 diagram` as SVG (or the install hint), `m2v2 interactive`
from the command line, and the figures script."""

import stat
import subprocess
import sys

from m2v2.cli import main

from conftest import DIAGRAMS, ROOT


def test_diagram_is_svg_where_graphviz_is_installed(tmp_path, monkeypatch, capsys):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "dot"   # stands in for Graphviz: `dot -Tsvg IN -o OUT` writes OUT
    fake.write_text('#!/bin/sh\nprintf "<svg/>" > "$4"\n')
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{bin_dir}:/usr/bin:/bin")
    out = tmp_path / "d" / "stand.svg"
    assert main(["diagram", str(DIAGRAMS / "stand.yaml"), "--out", str(out)]) == 0
    assert out.read_text() == "<svg/>" and out.with_suffix(".dot").is_file()
    assert f"wrote {out}" in capsys.readouterr().out


def test_diagram_without_graphviz_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))   # no dot here
    out = tmp_path / "stand.svg"
    assert main(["diagram", str(DIAGRAMS / "stand.yaml"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert not out.exists() and out.with_suffix(".dot").is_file()
    assert "apt-get install graphviz" in text


def test_interactive_runs_for_its_duration(capsys):
    assert main(["interactive", str(DIAGRAMS / "stand.yaml"), "--duration", "0.05"]) == 0
    text = capsys.readouterr().out
    assert "paced at real time" in text and "stopped at t = 0.05 s" in text


def test_interactive_bad_scenario_is_one_line(capsys):
    assert main(["interactive", str(DIAGRAMS / "stand.yaml"), "--set", "visualization: {rate: -1}"]) == 1
    assert "visualization.rate" in capsys.readouterr().err


def test_figures_script_writes_figs_5_and_6(tmp_path):
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "figures.py"), "--only", "5", "--out", str(tmp_path)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    png = tmp_path / "fig05_06_capture_region.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert 10_000 < png.stat().st_size < 300_000   # a modest PNG for the README
