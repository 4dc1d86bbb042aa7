"""The ``lgswfs`` command: ``inspect`` and ``claims`` on real datasets, one-line errors with exit
code 1 for a file that cannot be read, 2 for a usage error."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import xarray as xr
from conftest import CLAIMS_CONFIG as CFG

from lgswfs import cli
from lgswfs.pipeline.datasets import write_dataset
from lgswfs.pipeline.variables import variable
from lgswfs.stages import claims


@pytest.fixture
def claims_file(tmp_path):
    """A claims table of the real stage, written as the pipeline writes it, with rows that agree
    (the 8 m s_RON ratio, the photons at magnitude 10), one that differs (the 40 m s_RON ratio)
    and rows not computed."""
    ratios = xr.Dataset(
        {"ratio_s_ron": ("telescope", [3.2, 9.0]), "ratio_s_gamma": ("telescope", [1.0, 1.7])},
        coords={"telescope": ["a", "b"]},
    )
    ds = claims.table(CFG, {"ratios": ratios})
    path = tmp_path / "claims.nc"
    write_dataset(ds, path, stage="claims", config_slice=CFG, model="paper_claims_against_pipeline")
    return path, ds


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_console_script_is_main(repo):
    with open(repo / "pyproject.toml", "rb") as f:
        assert tomllib.load(f)["project"]["scripts"]["lgswfs"] == "lgswfs.cli:main"


def test_claims_prints_every_row_aligned(claims_file, capsys):
    path, ds = claims_file
    code, out, err = run(capsys, "claims", str(path))
    assert code == 0 and err == ""
    lines = out.splitlines()
    header, rows = lines[0], lines[1 : 1 + ds.sizes["claim"]]
    assert header.split() == ["claim", "paper", "computed", "verdict"]
    assert [r.split()[0] for r in rows] == list(ds["claim"].values)
    # aligned: every column starts where its header does
    for name in ("paper", "computed", "verdict"):
        col = header.index(name)
        assert all(r[col - 2 : col] == "  " and r[col] != " " for r in rows)
    row = {r.split()[0]: r for r in rows}
    ron_40 = row["sec2.3.ratio_s_ron_40m"]
    assert ron_40.endswith("differs") and " 9 " in ron_40
    assert row["sec2.3.ratio_s_ron_8m"].endswith("agrees")
    assert row["abstract.ltao_sh_minus_pwfs"].endswith("not computed")
    assert "—" in row["abstract.ltao_sh_minus_pwfs"]  # no value
    # photons per frame at m = 10 on 16 m: 8.96e9 × 1e-4 × π 8² × 1e-3 = 1.8015e5
    assert "1.802e+05 photon" in row["sec2.2.photons_mag10_16m"]
    n = {v: int(np.sum(ds["verdict"].values == v)) for v in ("agrees", "differs", "not computed")}
    assert lines[-1] == (
        f"{ds.sizes['claim']} claims — agrees: {n['agrees']}, differs: {n['differs']}, "
        f"not computed: {n['not computed']}"
    )


def test_claims_differs_shows_only_rows_that_do_not_agree(claims_file, capsys):
    path, ds = claims_file
    code, out, _ = run(capsys, "claims", str(path), "--differs")
    assert code == 0
    lines = out.splitlines()
    shown = [line.split()[0] for line in lines[1 : lines.index("")]]
    expected = [
        c for c, v in zip(ds["claim"].values, ds["verdict"].values, strict=True) if v != "agrees"
    ]
    assert shown == expected
    assert "sec2.3.ratio_s_ron_40m" in shown and "sec2.3.ratio_s_ron_8m" not in shown
    assert "sec2.2.photons_mag10_16m" not in shown
    assert lines[-1].startswith(f"{len(expected)} shown of {ds.sizes['claim']} claims")


def test_claims_shows_the_standard_error_of_e2e_values(tmp_path, capsys):
    ds = claims.table(CFG, {})
    ds["computed"].loc["sec2.3.ratio_s_ron_8m"] = 0.123456
    ds["computed_sem"].loc["sec2.3.ratio_s_ron_8m"] = 0.0042
    write_dataset(ds, tmp_path / "c.nc", stage="claims", config_slice={}, model="m")
    _, out, _ = run(capsys, "claims", str(tmp_path / "c.nc"))
    assert "0.1235 ± 0.0042" in next(x for x in out.splitlines() if "ratio_s_ron_8m" in x)


def test_claims_default_path(tmp_path, monkeypatch, capsys, claims_file):
    path, _ = claims_file
    (tmp_path / "results").mkdir()
    path.rename(tmp_path / "results" / "claims.nc")
    monkeypatch.chdir(tmp_path)
    assert run(capsys, "claims")[0] == 0


def test_inspect_still_describes_datasets(claims_file, capsys):
    path, _ = claims_file
    code, out, err = run(capsys, "inspect", str(path), str(path))
    assert code == 0 and err == ""
    assert out.count(f"{path}\n") == 2 and "stage:    claims" in out


def _text_file(tmp_path):
    p = tmp_path / "notes.nc"
    p.write_text("not a dataset\n")
    return p


@pytest.mark.parametrize("command", ["inspect", "claims"])
@pytest.mark.parametrize(
    ("make", "problem"),
    [
        (lambda t: t / "missing.nc", "no such file"),
        (_text_file, "not a NetCDF file (NetCDF: Unknown file format)"),
        (lambda t: t, "is a directory"),
    ],
)
def test_unreadable_file_is_one_line_on_stderr(tmp_path, capsys, command, make, problem):
    path = make(tmp_path)
    code, out, err = run(capsys, command, str(path))
    assert code == 1 and out == ""
    assert err == f"lgswfs {command}: {path}: {problem}\n"


@pytest.mark.parametrize("command", ["inspect", "claims"])
def test_permission_denied(tmp_path, capsys, monkeypatch, command):
    # the tests may run as root, for whom chmod does not deny reading: the netCDF library's error
    def denied(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(xr, "open_dataset", denied)
    path = tmp_path / "secret.nc"
    code, _, err = run(capsys, command, str(path))
    assert code == 1 and err == f"lgswfs {command}: {path}: permission denied\n"


def test_inspect_reports_the_bad_file_and_describes_the_others(claims_file, tmp_path, capsys):
    path, _ = claims_file
    code, out, err = run(capsys, "inspect", str(tmp_path / "x.nc"), str(path))
    assert code == 1
    assert err == f"lgswfs inspect: {tmp_path / 'x.nc'}: no such file\n"
    assert out.startswith(f"{path}\n")


def test_claims_of_another_dataset_names_what_is_missing(tmp_path, capsys):
    other = xr.Dataset(
        {"computed": variable("computed", "claim", [1.0])},
        coords={"claim": variable("claim", "claim", np.array(["a"], dtype=object))},
    )
    path = tmp_path / "other.nc"
    write_dataset(other, path, stage="x", config_slice={}, model="m")
    code, out, err = run(capsys, "claims", str(path))
    assert code == 1 and out == ""
    assert err == (
        f"lgswfs claims: {path}: not a claims table (no paper_value, computed_sem, unit, verdict)\n"
    )


@pytest.mark.parametrize("argv", [[], ["claims", "a.nc", "b.nc"], ["inspect"], ["frobnicate"]])
def test_usage_errors_exit_with_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    assert "usage: lgswfs" in capsys.readouterr().err


def test_claims_show_the_linear_model_beside_a_residual_value(tmp_path, capsys):
    """A 40 m prediction with the residual noise model: the row shows its value and, beside
    it, the linear model's."""
    dims = ("case", "threshold")
    lin = np.array([[8.3, 7.3], [9.3, 8.1], [14.4, 13.6]])
    pred = xr.Dataset(
        {
            "limiting_magnitude": (dims, lin),
            "limiting_magnitude_photon": (dims, lin + 0.5),
            "limiting_magnitude_residual_noise": (dims, lin - 0.25),
        },
        coords={"case": ["sh_lgs", "pwfs_lgs", "pwfs_ngs"], "threshold": [0.5, 0.8]},
        attrs={"diameter_m": 40.0},
    )
    cfg = {**CFG, "predictions": {"p40": 40.0}}
    path = tmp_path / "claims.nc"
    ds = claims.table(cfg, {"prediction/p40": pred})
    write_dataset(ds, path, stage="claims", config_slice=cfg, model="paper_claims_against_pipeline")
    code, out, _ = run(capsys, "claims", str(path))
    row = next(r for r in out.splitlines() if r.startswith("sec3.2.sh_lgs_in_return_band"))
    assert code == 0 and "8.05 mag (linear model 8.3)" in row
    ron = next(r for r in out.splitlines() if r.startswith("sec3.2.sh_ron_matters"))
    assert "linear model" not in ron  # both models: the same RON loss (linear)
