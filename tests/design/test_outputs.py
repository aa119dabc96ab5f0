"""The outputs of a design run: summary.json records the inputs, version, absolute source and a manifest of
every file written; drifts are fractions in the JSON (percent only in summary.txt); the table shows the full
recommended label; a rerun removes the stale files of the previous run (never a file shuntcircuit did not
write); Fig. 11 shows the recommended design beside the fit. Uses the session's benchmark design only."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import shuntcircuit
from shuntcircuit.design.report import (
    fit_figure,
    read_manifest,
    remove_stale_outputs,
    summary_dict,
    summary_text,
    write_summary,
)

pytestmark = pytest.mark.ngspice


def _netlist_copy(result, tmp_path) -> Path:
    nd = tmp_path / "netlists" / result.config.name
    shutil.copytree(result.netlist_dir, nd)
    return nd


def test_summary_json_records_inputs_version_source_and_manifest(benchmark_design, tmp_path):
    r = benchmark_design
    nd = _netlist_copy(r, tmp_path)
    out = tmp_path / "out"
    paths = write_summary(r, out, netlist_dir=nd)
    data = json.loads(paths["summary.json"].read_text())
    assert data["version"] == shuntcircuit.__version__
    src = data["source"]
    assert src == "<built-in benchmark>" or Path(src).is_absolute()
    inp = data["inputs"]
    cfg = r.config
    assert inp["plate"] == pytest.approx({k: getattr(cfg.plate, k) for k in ("Lx", "Ly", "h", "E", "nu", "rho", "eta")})
    assert inp["material"]["name"] == cfg.material.name
    assert inp["material"]["d31"] == pytest.approx(cfg.material.d31)
    assert [p["name"] for p in inp["patches"]] == [p.name for p in cfg.patches]
    for p, spec in zip(inp["patches"], cfg.patches, strict=True):
        assert (p["x"], p["y"], p["a"], p["b"], p["thickness"]) == pytest.approx(
            (spec.geometry.x, spec.geometry.y, spec.geometry.a, spec.geometry.b, spec.thickness)
        )
    assert inp["band"]["f_max"] == cfg.band.f_max
    for key in ("fit", "opamp", "stability", "search", "ensemble"):
        assert isinstance(inp[key], dict) and inp[key]
    assert inp["stability"]["drift"] == cfg.stability.drift
    assert "units" in data and any("drift" in k for k in data["units"])
    m = data["manifest"]
    assert {"summary.txt", "summary.json"} <= set(m["out"])
    assert Path(m["netlist_dir"]) == nd.resolve()
    assert len(m["netlists"]) == sum(len(d.netlists) + len(d.build_files) for d in r.patches) > 0
    assert {f"{d.name}_bom.csv" for d in r.patches} <= set(m["netlists"])
    for name in m["out"]:
        assert (Path(m["out_dir"]) / name).is_file()
    for name in m["netlists"]:
        assert (Path(m["netlist_dir"]) / name).is_file()


def test_a_config_file_source_is_recorded_absolute(benchmark_design, monkeypatch, tmp_path):
    import dataclasses

    r = dataclasses.replace(benchmark_design, config=dataclasses.replace(benchmark_design.config, source="x.toml"))
    monkeypatch.chdir(tmp_path)
    assert summary_dict(r)["source"] == str((tmp_path / "x.toml").resolve())


def _walk(obj, key=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _walk(v, k)
    elif isinstance(obj, list):
        for v in obj:
            yield from _walk(v, key)
    else:
        yield key, obj


def test_drifts_are_fractions_in_json_and_percent_in_text(benchmark_design):
    r = benchmark_design
    data = summary_dict(r)
    d = r.patches[0]
    assert d.recommended is not None and d.recommended.as_built is not None
    lo, hi = d.recommended.as_built.drift_range
    # an unbounded side is the string "inf" in JSON
    assert [float(x) for x in data["patches"][0]["recommended"]["as_built"]["drift_range"]] == pytest.approx([lo, hi])
    assert data["inputs"]["stability"]["drift"] == pytest.approx(r.config.stability.drift)
    assert [c["cp_drift"] for c in data["coupled_recommended"]] == pytest.approx(list(r.drifts))
    drifts = [
        (k, v)
        for k, v in _walk(data)
        if "drift" in k and not k.endswith("_hz") and isinstance(v, int | float) and not isinstance(v, bool)
    ]
    # fractions: a drift of Cp is not below -1 (Cp >= 0); the same drift in percent (-5.9) would not be
    assert any(v < 0 for _, v in drifts) and all(v >= -1 for _, v in drifts), [kv for kv in drifts if kv[1] < -1]
    # and the N-patch check's range is its own (fraction) range
    assert [float(x) for x in data["modal_recommended"]["drift_range"]] == pytest.approx(
        list(r.modal_recommended.drift_range)
    )
    text = summary_text(r)
    assert f"{lo:+.2%} .. {hi:+.2%}" in text
    import re

    assert not re.search(r"[+-]\d+\.\d{4} \.\. [+-]\d+\.\d{4}", text)  # no fraction range left in the text


def test_rerun_removes_stale_outputs_and_keeps_foreign_files(benchmark_design, benchmark_figures, tmp_path):
    r = benchmark_design
    nd = _netlist_copy(r, tmp_path)
    out = tmp_path / "out"
    # a "previous run" with a figure of a patch that is gone
    out.mkdir()
    stale_fig = out / "fig11_fit_P9.png"
    stale_fig.write_bytes(b"\x89PNG old")
    write_summary(r, out, files=[stale_fig], netlist_dir=nd)
    previous = read_manifest(out)
    assert "fig11_fit_P9.png" in previous["out"]
    # a stale netlist written by shuntcircuit and a user's file
    real = next(iter(r.patches[0].netlists.values()))
    shutil.copy(real, nd / "P9.cir")
    (nd / "notes.cir").write_text("* my own notes\nR1 a b 1k\n.end\n")
    (out / "notes.txt").write_text("mine")
    # this run: figures and summary again (no new design); the figures are write_figures(r, ..., ensemble=False)
    # of this same result, drawn once for the session and copied in
    figs = {name: Path(shutil.copy(p, out / name)) for name, p in benchmark_figures.items()}
    write_summary(r, out, files=figs.values(), netlist_dir=nd)
    current = read_manifest(out)
    removed = remove_stale_outputs(previous, current)
    assert set(removed) == {stale_fig, nd / "P9.cir"}
    assert not stale_fig.exists() and not (nd / "P9.cir").exists()
    assert (nd / "notes.cir").exists() and (out / "notes.txt").exists()
    for name in current["out"]:
        assert (out / name).is_file()
    for name in current["netlists"]:
        assert (nd / name).is_file()
    assert remove_stale_outputs(current, read_manifest(out)) == []  # idempotent


def test_manifest_entries_outside_the_folder_are_never_removed(benchmark_design, tmp_path):
    victim = tmp_path / "victim.png"
    victim.write_bytes(b"x")
    out = tmp_path / "out"
    out.mkdir()
    previous = {"out": ["../victim.png", str(victim)], "out_dir": str(out)}
    current = {"out": [], "out_dir": str(out), "netlist_dir": None, "netlists": []}
    assert remove_stale_outputs(previous, current) == []
    assert victim.exists()


def test_fig11_shows_the_recommended_design_beside_the_fit(benchmark_design):
    import matplotlib.pyplot as plt

    from shuntcircuit.plots.fitting import plot_fit

    r = benchmark_design
    d = r.patches[0]
    assert d.recommended is not None
    base = plot_fit(r.f, d.Z_target, d.fit.oneport.impedance(r.f), band=r.fit_band)
    fig = fit_figure(r, d)
    try:
        n_base = [len(a.get_lines()) for a in base.axes if a.get_lines()]
        n_new = [len(a.get_lines()) for a in fig.axes if a.get_lines()]
        assert n_new == [n + 1 for n in n_base]
        labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
        assert any(d.recommended.label in lab for lab in labels)
    finally:
        plt.close(base)
        plt.close(fig)


def test_summary_names_the_material_and_carries_the_remarks(benchmark_design):
    from shuntcircuit.design.report import summary_dict, summary_text

    text = summary_text(benchmark_design)
    assert "material PZT-5A" in text
    data = summary_dict(benchmark_design)
    assert data["remarks"] == [r.to_dict() for r in benchmark_design.remarks] and data["remarks"]
    assert any("Lo1" in r["text"] for r in data["remarks"])  # the benchmark fit's Lo1
    assert all(f"remark: {r['text']}" in text for r in data["remarks"])


def test_verbose_stage_timings_wall_and_cpu(benchmark_design):
    from shuntcircuit.cli import build_parser
    from shuntcircuit.design.report import timing_table

    res = benchmark_design
    assert set(res.cpu_timings) == set(res.timings) and "recommend" in res.timings
    assert all(c >= 0 for c in res.cpu_timings.values())
    # the stages add up to the whole job, in wall and in CPU time
    parts = [k for k in res.timings if k != "total"]
    assert sum(res.timings[k] for k in parts) == pytest.approx(res.timings["total"], rel=1e-3)
    assert sum(res.cpu_timings[k] for k in parts) == pytest.approx(res.cpu_timings["total"], rel=1e-3, abs=1e-3)
    table = timing_table(res).splitlines()
    assert table[0].split() == ["stage", "wall", "(s)", "CPU", "(s)", "CPU/wall"] and len(table) == len(res.timings) + 1
    assert build_parser().parse_args(["design", "--verbose"]).verbose
