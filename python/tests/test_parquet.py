"""`follicle study --format parquet`: pandas and polars read results.parquet directly, with the
columns and values of results.csv (exactly: the CSV holds each float in round-trip form)."""

import pandas as pd
import pytest

from conftest import LUO, cli


def study_file(tmp_path):
    path = tmp_path / "s.ron"
    path.write_text(
        f'Study(schema_version: 1, name: "s", model: "{LUO}", '
        'vary: [Param(name: "k2", values: Log(from: 1e3, to: 1e6, points: 23)), '
        'Param(name: "k3", values: Log(from: 1e3, to: 1e6, points: 19))], '
        'outputs: [R(name: "r_rs", at: Param("x_rs")), Shape], '
        'feasible: [MaxAbsR(at: Param("x_rs"), below: 4.8e-6)])'
    )
    return path


def test_pandas_reads_parquet_as_the_csv(tmp_path):
    study = study_file(tmp_path)
    cli("study", study, "--out", tmp_path / "c")
    cli("study", study, "--out", tmp_path / "p", "--format", "parquet")
    csv = pd.read_csv(tmp_path / "c" / "results.csv")
    pq = pd.read_parquet(tmp_path / "p" / "results.parquet")
    assert list(pq.columns) == list(csv.columns)
    assert list(pq.columns)[0] == "point" and pq["point"].tolist() == list(range(23 * 19))
    assert str(pq["feasible"].dtype) == "bool" and pq["sign_changes"].dtype.kind == "i"
    pd.testing.assert_frame_equal(pq, csv, check_dtype=False, check_exact=True)


def test_polars_reads_parquet_if_installed(tmp_path):
    pl = pytest.importorskip("polars")
    study = study_file(tmp_path)
    cli("study", study, "--out", tmp_path / "p", "--format", "parquet")
    frame = pl.read_parquet(tmp_path / "p" / "results.parquet")
    assert frame.height == 23 * 19 and frame.columns[0] == "point"
