"""Model.sweep and follicle_fem.study, checked against `follicle study` and single solves."""

import csv
import math

import numpy as np
import pytest

import follicle_fem as ff
from conftest import CANTILEVER, LUO, MODELS, cli


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [r[k] for r in rows] for k in rows[0]}


def cli_study(tmp_path, vary, outputs="R(name: \"r_rs\", at: Param(\"x_rs\")), Shape,", model=LUO, name="s"):
    study = tmp_path / f"{name}.ron"
    study.write_text(
        f'Study(schema_version: 1, name: "{name}", model: "{model}", vary: [{vary}], outputs: [{outputs}])'
    )
    out = tmp_path / f"{name}-out"
    cli("study", study, "--out", out)
    return study, read_csv(out / "results.csv")


K3 = np.logspace(5, 6, 7)


def ron_list(values):
    """A RON list of floats (repr round-trips f64 exactly)."""
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def test_zipped_sweep_equals_cli_study(tmp_path):
    m = ff.load(LUO)
    r = m.sweep(k3=K3, as_frame=False)
    _, table = cli_study(tmp_path, f"Param(name: \"k3\", values: List({ron_list(K3)}))")
    # The same study engine and sweep solver; the CSV prints f64 round-trip exact: equality.
    np.testing.assert_array_equal(r["k3"], np.array(table["k3_N_per_m"], float))
    np.testing.assert_array_equal(r["r_rs"], np.array(table["r_rs_m"], float))
    assert list(r["shape"]) == table["shape"]
    np.testing.assert_array_equal(r["sign_changes"], np.array(table["sign_changes"], int))
    assert r["r_rs"].dtype == np.float64 and r["sign_changes"].dtype == np.int64


def test_grid_sweep_equals_cli_grid_in_order(tmp_path):
    m = ff.load(LUO)
    k2 = [1e4, 3e4, 1e5]
    r = m.sweep(k3=K3[:3], k2=k2, grid=True, as_frame=False)
    vary = f"Param(name: \"k3\", values: List({ron_list(K3[:3])})), Param(name: \"k2\", values: List({ron_list(k2)}))"
    _, table = cli_study(tmp_path, vary)
    np.testing.assert_array_equal(r["k3"], np.array(table["k3_N_per_m"], float))
    np.testing.assert_array_equal(r["k2"], np.array(table["k2_N_per_m"], float))
    np.testing.assert_array_equal(r["r_rs"], np.array(table["r_rs_m"], float))
    assert len(r["k3"]) == 9 and list(r["k3"][:3]) == [K3[0]] * 3  # first argument slowest


def test_sweep_points_equal_single_solves():
    m = ff.load(LUO)
    rdof = m.solve().reactions[0]["dof"]
    outputs = ["W4 Uy", "force k3", f"reaction {rdof}", "end 1 From Moment", "k5"]
    r = m.sweep(k3=K3, k2=2e4, outputs=outputs, as_frame=False)
    for i, k3 in enumerate(K3):
        s = m.solve(k3=k3, k2=2e4)
        forces = {f["name"]: f["force"] for f in s.spring_forces}
        reactions = {x["dof"]: x["value"] for x in s.reactions}
        moment = s.end_forces[0]["moment"][0]
        # The sweep factors a condensed system (Schur complement), the single solve the whole
        # one: rounding differences only, far below 1e-9 relative.
        assert r["r_rs"][i] == pytest.approx(s.r_rs, rel=1e-9)
        assert r["shape"][i] == s.shape
        assert r["W4 Uy"][i] == pytest.approx(s.dof("W4 Uy"), rel=1e-9)
        assert r["force k3"][i] == pytest.approx(forces["k3"], rel=1e-9)
        # Penalty reactions are β times a small constraint violation: fewer digits (1e-6).
        assert r[f"reaction {rdof}"][i] == pytest.approx(reactions[rdof], rel=1e-6, abs=1e-12)
        assert r["end 1 From Moment"][i] == pytest.approx(moment, rel=1e-9)
        assert r["k5"][i] == s.parameters["k5"]
    assert list(r["k2"]) == [2e4] * len(K3)


def test_sweep_of_a_plain_model_matches_the_closed_form():
    m = ff.load(CANTILEVER)
    E = np.linspace(100e9, 300e9, 5)
    r = m.sweep(E=E, outputs=["N10 Uy"], as_frame=False)
    inertia = math.pi * 5e-3**4 / 4
    # P L³ / 3EI with P = 1 N, L = 1 m; penalty constraints (β = 1e7 E): 1e-6 relative.
    np.testing.assert_allclose(r["N10 Uy"], 1.0 / (3 * E * inertia), rtol=1e-6)
    assert set(r) == {"E", "N10 Uy"}


def test_sweep_returns_a_dataframe_with_pandas():
    pd = pytest.importorskip("pandas")
    m = ff.load(LUO)
    df = m.sweep(k3=K3)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["k3", "r_rs", "shape", "sign_changes"]
    np.testing.assert_array_equal(df["r_rs"].to_numpy(), m.sweep(k3=K3, as_frame=False)["r_rs"])


def test_sweep_uses_the_models_overrides_and_threads():
    m = ff.load(LUO).with_overrides(k2=2e4)
    a = m.sweep(k3=K3, as_frame=False, threads=1)
    b = ff.load(LUO).sweep(k3=K3, k2=2e4, as_frame=False, threads=2)
    # Swept, k2's elements join the condensed part: rounding differences only (1e-9).
    np.testing.assert_allclose(a["r_rs"], b["r_rs"], rtol=1e-9)


def test_sweep_bad_input():
    m = ff.load(LUO)
    with pytest.raises(ff.ModelError, match="has 7 values but `k2` has 2"):
        m.sweep(k3=K3, k2=[1.0, 2.0])
    with pytest.raises(ff.ModelError, match="unknown parameter `nosuch`"):
        m.sweep(nosuch=K3)
    with pytest.raises(ff.ModelError, match="not a finite number"):
        m.sweep(k3=[1e5, np.nan])
    with pytest.raises(ff.ModelError, match="1-D array"):
        m.sweep(k3=np.ones((2, 2)))
    with pytest.raises(ff.ModelError, match="more than 1000000 points"):
        m.sweep(k1=np.ones(1000), k2=np.ones(1000), k3=np.ones(1000), grid=True)
    with pytest.raises(ff.ModelError, match="no such spring `nosuch`"):
        m.sweep(k3=K3, outputs=["force nosuch"])
    with pytest.raises(ff.ModelError, match="not a DOF kind"):
        m.sweep(k3=K3, outputs=["W4 Uz"])
    with pytest.raises(ff.ModelError, match="unknown node"):
        m.sweep(k3=K3, outputs=["Q4 Uy"])
    with pytest.raises(ff.ModelError, match="not constrained"):
        m.sweep(k3=K3, outputs=["reaction W4 Uy"])
    with pytest.raises(ff.ModelError, match="appear twice"):
        m.sweep(k3=K3, outputs=["k3"])
    with pytest.raises(ff.ModelError, match="write \"NODE KIND\""):
        m.sweep(k3=K3, outputs=["a b c d e"])
    # A point that cannot be solved names the point, as the CLI's study does.
    with pytest.raises(ff.ModelError, match="grid point E = "):
        m.sweep(E=[1e9, -1.0])


def test_study_file_returns_the_cli_table(tmp_path):
    path = MODELS / "studies" / "fig8.ron"
    out = tmp_path / "fig8"
    t = ff.study(path, out=out, as_frame=False)
    cli_out = tmp_path / "fig8-cli"
    cli("study", path, "--out", cli_out)
    table = read_csv(cli_out / "results.csv")
    assert list(t) == list(table)
    for k, v in table.items():
        if k == "shape":
            assert list(t[k]) == v
        else:
            np.testing.assert_array_equal(t[k], np.array(v, float))
    assert (out / "results.csv").read_bytes() == (cli_out / "results.csv").read_bytes()
    assert (out / "fig8b_response.svg").exists()


def test_study_feasible_column_and_errors(tmp_path):
    study, table = cli_study(
        tmp_path, "Param(name: \"k3\", values: List([1e5, 1e6]))",
        outputs="R(name: \"r_rs\", at: Param(\"x_rs\")),", name="rule",
    )
    text = study.read_text().replace("outputs:", "feasible: [MaxAbsR(at: Param(\"x_rs\"), below: 1e-6)], outputs:")
    study.write_text(text)
    t = ff.study(study, as_frame=False)
    assert t["feasible"].dtype == bool
    assert list(t["feasible"]) == list(np.abs(t["r_rs_m"]) < 1e-6)
    bad = tmp_path / "bad.ron"
    bad.write_text(text.replace("vary:", "vari:"))
    p = cli("study", bad, check=False)
    with pytest.raises(ff.ModelError) as e:
        ff.study(bad)
    assert "error: " + str(e.value) == p.stderr.strip()
