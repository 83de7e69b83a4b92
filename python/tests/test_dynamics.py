"""Model.modal and Model.transient, checked against `follicle modal/transient --json` and
closed forms."""

import math

import numpy as np
import pytest

import follicle_fem as ff
from conftest import CANTILEVER, DYNAMIC, cli_json


def test_modal_equals_cli_and_the_cantilever_closed_form():
    m = ff.load(CANTILEVER)
    modal = m.modal(modes=3)
    report = cli_json("modal", CANTILEVER, "--modes", "3")
    np.testing.assert_array_equal(modal.frequencies, report["frequencies_hz"])
    np.testing.assert_array_equal(modal.omega, report["omega_rad_s"])
    np.testing.assert_array_equal(modal.shapes, np.array(report["modes"]))
    assert modal.shapes.shape == (3, len(m.dof_labels))
    assert [f"{d}" for d in modal.dof_labels] == [d.split(" ", 1)[1] for d in report["dofs"]]
    assert modal.massless == report["massless"]
    # f_n = (β_n L)² √(EI/ρA L⁴) / 2π (file header); 10 consistent-mass elements: the first
    # three within 0.1 % (the FE error grows with the mode number, ~1e-5 for the first).
    E, r, rho, L = 200e9, 5e-3, 7850.0, 1.0
    EI, rhoA = E * math.pi * r**4 / 4, rho * math.pi * r**2
    closed = [(b**2) * math.sqrt(EI / (rhoA * L**4)) / (2 * math.pi) for b in (1.8751, 4.6941, 7.8548)]
    np.testing.assert_allclose(modal.frequencies, closed, rtol=1e-3)


def test_modal_bad_input():
    m = ff.load(CANTILEVER)
    with pytest.raises(ff.ModelError, match="at least 1"):
        m.modal(modes=0)
    with pytest.raises(ff.ModelError, match="unknown parameter"):
        m.modal(nosuch=1.0)


def test_transient_equals_cli_and_settles_to_statics():
    m = ff.load(DYNAMIC)
    run = m.transient(t_end=0.02, dt=1e-4)
    report = cli_json("transient", DYNAMIC, "--t-end", "0.02", "--dt", "1e-4")
    np.testing.assert_array_equal(run.t, report["t"])
    np.testing.assert_array_equal(run.u[-1], report["u_final"])
    np.testing.assert_array_equal(run.r_rs, report["r_rs"])
    assert run.u.shape == (len(run.t), len(m.dof_labels))
    # r(x, t) at the RS depth is r_rs(t) (same interpolation).
    np.testing.assert_array_equal(run.r([run.x_rs])[:, 0], run.r_rs)
    rx = run.r()
    assert rx.shape == (len(run.t), len(run.depths))
    # A ramp-and-hold with tissue damping settles to the static solution (exact elimination):
    # the CLI's settle measure, checked independently here (1 %: 20 ms ≫ the 1 ms relaxation).
    statics = m.solve(bc="elimination")
    np.testing.assert_allclose(run.u[-1], statics.dofs, rtol=0, atol=0.01 * np.abs(statics.dofs).max())
    assert run.r_rs[-1] == pytest.approx(statics.r_rs, rel=0.01)
    assert run.r_rs[0] == 0.0  # from rest


def test_transient_bad_input_and_plain_models():
    m = ff.load(DYNAMIC)
    with pytest.raises(ff.ModelError, match="option --dt"):
        m.transient(t_end=0.01, dt=-1.0)
    with pytest.raises(ff.ModelError, match="option --hht"):
        m.transient(t_end=0.01, dt=1e-3, hht=0.5)
    run = m.transient(t_end=0.002, dt=1e-3, hht=0.1)
    with pytest.raises(ff.ModelError, match="outside the whisker chain"):
        run.r([1.0])
    plain = ff.load(CANTILEVER).transient(t_end=1e-3, dt=1e-4)
    assert plain.r_rs is None and plain.x_rs is None
    with pytest.raises(ff.ModelError, match="no `follicle` section"):
        plain.r()
