"""Pickling by source and overrides, and a sweep spread over a Dask LocalCluster."""

import pickle

import numpy as np
import pytest

import follicle_fem as ff
from conftest import LUO


def test_pickle_round_trip_keeps_source_case_and_overrides(tmp_path):
    m = ff.load(LUO).with_overrides(k3=5e5)
    back = pickle.loads(pickle.dumps(m))
    assert back.overrides == {"k3": 5e5} and back.name == m.name
    np.testing.assert_array_equal(back.solve().dofs, m.solve().dofs)
    # The source travels with the pickle: the file may change or go afterwards.
    copy = tmp_path / "copy.ron"
    copy.write_text(LUO.read_text())
    c = ff.load(copy)
    data = pickle.dumps(c)
    copy.write_text("garbage")
    np.testing.assert_array_equal(pickle.loads(data).solve().dofs, c.solve().dofs)
    s = ff.loads(LUO.read_text(), path=str(LUO))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(s)).solve().dofs, c.solve().dofs)


def test_corrupt_pickle_state_is_a_model_error():
    with pytest.raises(ff.ModelError):
        ff._native._from_state("Model(", "<x>", None, [])
    with pytest.raises(ff.ModelError, match="unknown parameter"):
        ff._native._from_state(LUO.read_text(), str(LUO), None, [("nosuch", 1.0)])


def _chunk(model, k3):
    return model.sweep(k3=k3, as_frame=False)


def test_dask_local_cluster_sweep_equals_single_process(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    import dask

    # Dask's scratch space (worker folders, lock files) inside the test's own temporary folder,
    # not a dask-scratch-space left in the system temp dir.
    dask.config.set({"temporary-directory": str(tmp_path)})
    m = ff.load(LUO).with_overrides(k2=2e4)
    k3 = np.logspace(5, 6, 40)
    single = m.sweep(k3=k3, as_frame=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, local_directory=str(tmp_path)
    ) as cluster:
        with distributed.Client(cluster) as client:
            futures = client.map(_chunk, [m] * 4, np.array_split(k3, 4))
            parts = client.gather(futures)
            assert len(client.scheduler_info()["workers"]) == 2
    for key in ("k3", "r_rs", "sign_changes"):
        np.testing.assert_array_equal(np.concatenate([p[key] for p in parts]), single[key])
    assert list(np.concatenate([p["shape"] for p in parts])) == list(single["shape"])
