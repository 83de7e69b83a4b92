"""load/loads, parameters, overrides, solve and errors, checked against `follicle solve --json`
and closed forms."""

import json
import math

import numpy as np
import pytest

import follicle_fem as ff
from conftest import CANTILEVER, LUO, cli_error, cli_json


def test_load_lists_parameters_as_the_cli_uses_them():
    m = ff.load("models/luo2021.ron")
    assert m.name == "luo2021" and m.path == "models/luo2021.ron"
    names = [p.name for p in m.parameters]
    report = cli_json("solve", "models/luo2021.ron")
    # The JSON object is keyed by name (serde_json sorts its keys); the list is in file order.
    assert sorted(names) == sorted(report["parameters"]) and names[0] == "E"
    for p in m.parameters:
        assert p.value == report["parameters"][p.name]
        assert isinstance(p.unit, str) and isinstance(p.source, str) and p.expression
    k3 = m.parameter("k3")
    assert k3.unit == "N/m" and k3.source
    assert m.has_follicle and len(m.dof_labels) == 20


def test_solve_equals_cli_json():
    m = ff.load("models/luo2021.ron")
    for bc in ("penalty", "elimination"):
        s = m.solve(bc=bc, k3=1e6)
        report = cli_json("solve", "models/luo2021.ron", "--bc", bc, "--set", "k3=1e6")
        # The same code computes both; JSON prints f64 round-trip exact, so equality is exact.
        np.testing.assert_array_equal(s.dofs, report["dofs"])
        assert s.dof_labels == [row["dof"] for row in report["dof_table"]]
        assert s.dof_units == [row["unit"] for row in report["dof_table"]]
        assert s.reactions == report["reactions"]
        assert s.spring_forces == report["spring_forces"]
        ends = [{k: tuple(v) if isinstance(v, list) else v for k, v in e.items()} for e in report["end_forces"]]
        assert s.end_forces == ends
        assert s.r_rs == report["r_rs"] and s.shape == report["shape"] and s.x_rs == report["x_rs"]
        assert s.sign_changes == report["sign_changes"]
        for key in "xufr":
            np.testing.assert_array_equal(s.profile[key], report["profile"][key])
        assert s.landmarks == dict(map(tuple, report["landmarks"]))
        assert s.penalty_beta == report["penalty_beta"] and s.bc == bc
        assert json.loads(s.to_json()) == report
        assert s.parameters["k3"] == 1e6


def test_baseline_r_rs_is_the_papers():
    # Paper Fig 8 base value r(RS) = 2.86 µm; the model reproduces it to the paper's rounding
    # (2.87 µm here, README "Quick start"): 1 % covers the last printed digit.
    s = ff.load(LUO).solve()
    assert s.r_rs == pytest.approx(2.86e-6, rel=0.01)
    assert s.shape in ("C", "S1", "S2")
    # r = u − f by definition, at every profile sample.
    p = s.profile
    np.testing.assert_allclose(p["r"], p["u"] - p["f"], rtol=0, atol=1e-12 * np.abs(p["u"]).max())


def test_cantilever_closed_form_and_equilibrium():
    m = ff.load(CANTILEVER)
    s = m.solve(bc="elimination", tip_force=2.0)
    pr = s.parameters
    inertia = math.pi * pr["radius"] ** 4 / 4
    # Hermite beams are exact for nodal loads: P L³ / 3EI to rounding (1e-10).
    tip = s.dof("N10 Uy")
    assert tip == pytest.approx(2.0 * pr["length"] ** 3 / (3 * pr["E"] * inertia), rel=1e-10)
    # Equilibrium: the reactions balance the tip force and its moment about the root.
    r = {x["dof"]: x["value"] for x in s.reactions}
    assert r["N0 Uy"] == pytest.approx(-2.0, rel=1e-10)
    assert r["N0 Rz"] == pytest.approx(-2.0 * pr["length"], rel=1e-10)
    assert s.r_rs is None and s.shape is None and s.profile is None and s.landmarks is None
    assert s.spring_forces == []


def test_loads_equals_load_and_case():
    text = LUO.read_text()
    a = ff.load(LUO).solve(k2=3e4)
    b = ff.loads(text, path=str(LUO)).solve(k2=3e4)
    np.testing.assert_array_equal(a.dofs, b.dofs)
    assert ff.loads(text).path == "<string>"


def test_with_overrides_and_call_overrides():
    m = ff.load(LUO)
    m2 = m.with_overrides(k3=1e6, k2=2e4)
    assert m2.overrides == {"k3": 1e6, "k2": 2e4} and m.overrides == {}
    assert m2.parameter("k3").value == 1e6
    np.testing.assert_array_equal(m2.solve().dofs, m.solve(k3=1e6, k2=2e4).dofs)
    # A call's override replaces the model's.
    np.testing.assert_array_equal(m2.solve(k3=2e5).dofs, m.solve(k3=2e5, k2=2e4).dofs)


def test_unknown_parameter_has_the_cli_message():
    m = ff.load(LUO)
    expected = cli_error("solve", "models/luo2021.ron", "--set", "nosuch=1")
    with pytest.raises(ff.ModelError) as e:
        m.solve(nosuch=1.0)
    assert str(e.value) == expected
    assert isinstance(e.value, ValueError)
    with pytest.raises(ff.ModelError, match="unknown parameter `nosuch`"):
        m.parameter("nosuch")
    with pytest.raises(ff.ModelError, match="unknown parameter"):
        m.with_overrides(nosuch=2.0)


def test_bad_values_and_options():
    m = ff.load(LUO)
    with pytest.raises(ff.ModelError, match="finite number"):
        m.solve(k3=float("nan"))
    with pytest.raises(ff.ModelError, match="must be a number"):
        m.solve(k3="big")
    with pytest.raises(ff.ModelError, match='use "penalty"'):
        m.solve(bc="lagrange")
    with pytest.raises(ff.ModelError, match="no DOF labelled"):
        m.solve().dof("W9 Uy")


def test_parse_and_file_errors_are_located_as_in_the_cli(tmp_path):
    bad = tmp_path / "bad.ron"
    text = LUO.read_text().replace("nodes:", "nodez:", 1)
    bad.write_text(text)
    expected = cli_error("solve", bad)
    with pytest.raises(ff.ModelError) as e:
        ff.load(bad)
    assert str(e.value) == expected
    assert f"{bad}:" in expected and "nodez" in expected
    with pytest.raises(ff.ModelError) as e:
        ff.loads(text, path=str(bad))
    assert str(e.value) == expected
    missing = tmp_path / "missing.ron"
    with pytest.raises(ff.ModelError) as e:
        ff.load(missing)
    assert str(e.value) == cli_error("solve", missing)


def test_invalid_model_names_the_element(tmp_path):
    bad = tmp_path / "negative.ron"
    bad.write_text(LUO.read_text())
    expected = cli_error("solve", bad, "--set", "E=-1")
    with pytest.raises(ff.ModelError) as e:
        ff.load(bad).solve(E=-1.0)
    assert str(e.value) == expected


def test_repr_and_names():
    m = ff.load(CANTILEVER)
    assert "cantilever" in repr(m) and "cantilever" in repr(m.solve())
    assert m.node_names[0] == "N0" and m.element_names[0] == "b1"
    assert "Parameter(name=" in repr(m.parameters[0])


def test_transverse_equals_cli_json_and_composes_r():
    # A Space follicle deflected at phi = 30 deg with a stiffer dorsoventral k3: r leaves the
    # plane of deflection. The getter is the JSON's `transverse`; the magnitude and angle are
    # those of the vector (r_along, r_across) turned by psi (closed form, independent of the code
    # path: along = r_rs, across = r_rs_across).
    args = {"phi_deg": 30.0, "k3_dv": 1e6}
    s = ff.load("models/luo2021-3d.ron").solve(**args)
    report = cli_json("solve", "models/luo2021-3d.ron", "--set", "phi_deg=30", "--set", "k3_dv=1e6")
    t, ref = s.transverse, report["transverse"]
    for key in ("direction", "r_rs_across", "r_rs_magnitude", "r_rs_angle"):
        assert t[key] == ref[key], key
    np.testing.assert_array_equal(t["r_across"], ref["r_across"])
    assert len(t["r_across"]) == len(s.profile["x"])
    psi, along, across = t["direction"], s.r_rs, t["r_rs_across"]
    assert math.isclose(psi, math.radians(30.0), rel_tol=1e-12)
    ry = along * math.cos(psi) - across * math.sin(psi)
    rz = along * math.sin(psi) + across * math.cos(psi)
    # Rounding of a 2-vector rotation: a few ulps of |r|.
    assert math.isclose(t["r_rs_magnitude"], math.hypot(along, across), rel_tol=1e-12)
    assert math.isclose(t["r_rs_angle"], math.atan2(rz, ry), rel_tol=1e-12, abs_tol=1e-15)
    assert abs(across) > 1e-3 * abs(along), "the stiffer dorsoventral spring turns r out of the plane"
    assert ff.load("models/luo2021.ron").solve().transverse is None
