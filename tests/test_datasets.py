"""Dataset contract: attributes enforced, one catalogued name per quantity, provenance stored,
identical inputs give identical bytes, no partial file left by a killed writer."""

import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

from lgswfs import __version__
from lgswfs.cli import main
from lgswfs.pipeline.datasets import config_hash, dataset_config, open_dataset, write_dataset
from lgswfs.pipeline.variables import CATALOGUE, attrs, variable


def _dataset() -> xr.Dataset:
    return xr.Dataset(
        {"s_ron": variable("s_ron", ("mode",), np.linspace(0, 1, 5))},
        coords={"mode": variable("mode", "mode", np.arange(1, 6))},
    )


def test_round_trip_and_provenance(tmp_path):
    cfg = {"b": 2, "a": [1.0, 2.0]}
    path = write_dataset(_dataset(), tmp_path / "x.nc", stage="test", config_slice=cfg, model="m")
    ds = open_dataset(path)
    np.testing.assert_array_equal(ds["s_ron"], np.linspace(0, 1, 5))
    assert ds.attrs["Conventions"].startswith("CF-")
    assert ds.attrs["lgswfs_version"] == __version__
    assert ds.attrs["lgswfs_model"] == "m"
    assert dataset_config(ds) == cfg
    assert ds.attrs["lgswfs_config_sha256"] == config_hash({"a": [1.0, 2.0], "b": 2})


def test_identical_config_gives_identical_bytes(tmp_path):
    a = write_dataset(_dataset(), tmp_path / "a.nc", stage="t", config_slice={"k": 1}, model="m")
    b = write_dataset(_dataset(), tmp_path / "b.nc", stage="t", config_slice={"k": 1}, model="m")
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("attr", ["units", "long_name"])
def test_missing_attribute_is_refused(tmp_path, attr):
    ds = _dataset()
    del ds["s_ron"].attrs[attr]
    with pytest.raises(ValueError, match=f"s_ron.{attr}"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")
    assert not (tmp_path / "x.nc").exists()


def test_a_killed_writers_temporary_file_is_removed_by_the_next_writer(tmp_path):
    """A writer killed outright (SIGKILL) leaves `.x.nc.<random>.tmp`; writing x.nc again removes
    it, and leaves another dataset's temporary file alone."""
    (tmp_path / ".x.nc.k1ll3d.tmp").write_bytes(b"half a file")
    (tmp_path / ".y.nc.k1ll3d.tmp").write_bytes(b"being written")
    write_dataset(_dataset(), tmp_path / "x.nc", stage="t", config_slice={}, model="m")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".y.nc.k1ll3d.tmp", "x.nc"]


def test_sigterm_during_a_write_leaves_neither_the_dataset_nor_a_partial_file(tmp_path):
    """A cancelled cluster job gets SIGTERM: inside `logged` the stage exits with 143 (128 +
    SIGTERM) through its `finally` clauses, which remove the temporary file; the log says so."""
    script = textwrap.dedent(
        f"""
        import os, signal, time
        import numpy as np, xarray as xr
        from lgswfs.pipeline.datasets import write_dataset
        from lgswfs.pipeline.runtime import logged
        from lgswfs.pipeline.variables import variable

        to_netcdf = xr.Dataset.to_netcdf
        def killed_while_writing(self, path, *args, **kwargs):
            to_netcdf(self, path, *args, **kwargs)  # the temporary file is there
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(30)
        xr.Dataset.to_netcdf = killed_while_writing
        ds = xr.Dataset(
            {{"s_ron": variable("s_ron", ("mode",), np.ones(3))}},
            coords={{"mode": variable("mode", "mode", np.arange(1, 4))}},
        )
        with logged({str(tmp_path / "x.log")!r}, "t"):
            write_dataset(ds, {str(tmp_path / "x.nc")!r}, stage="t", config_slice={{}}, model="m")
        """
    )
    run = subprocess.run([sys.executable, "-c", script], timeout=60)
    assert run.returncode == 128 + signal.SIGTERM
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.log"]
    assert "failed after" in (tmp_path / "x.log").read_text()


def test_dimension_without_coordinate_is_refused(tmp_path):
    ds = xr.Dataset({"s_ron": variable("s_ron", ("n",), np.ones(3))})
    with pytest.raises(ValueError, match="dimension without coordinate"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")


def test_inspect_prints_units_shapes_and_provenance(tmp_path, capsys):
    path = write_dataset(
        _dataset(), tmp_path / "x.nc", stage="test", config_slice={"k": 3}, model="m"
    )
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    long = CATALOGUE["s_ron"].long_name
    for text in ["stage:    test", "s_ron", "[1]", long, "mode", '"k": 3', "(mode) 5"]:
        assert text in out


def test_reserved_attributes_are_refused(tmp_path):
    ds = _dataset()
    ds.attrs["source"] = "lgs"
    with pytest.raises(ValueError, match="reserved"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")


def test_a_name_outside_the_catalogue_is_refused(tmp_path):
    ds = _dataset().rename({"s_ron": "my_sensitivity"})
    with pytest.raises(ValueError, match="my_sensitivity: not in the catalogue"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")


def test_a_catalogued_name_with_another_description_is_refused(tmp_path):
    ds = _dataset()
    ds["s_ron"].attrs["long_name"] = "sensitivity"
    with pytest.raises(ValueError, match="s_ron: .* where the catalogue has"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")


def test_catalogue_units_and_suffixes():
    # sensor-dependent units are given by the stage, and only there
    assert attrs("interaction_matrix", units="rad-1")["units"] == "rad-1"
    with pytest.raises(ValueError, match="depend on the sensor"):
        attrs("interaction_matrix")
    with pytest.raises(ValueError, match="catalogued"):
        attrs("s_ron", units="rad")
    # the configured-LGS twin of a catalogued quantity
    assert attrs("s_ron_lgs")["long_name"] == CATALOGUE["s_ron"].long_name + ", configured LGS"
    with pytest.raises(KeyError):
        attrs("nonsense_lgs")


def test_one_name_per_quantity():
    """No two catalogued names share a description (the same quantity under two names), and
    every entry has one."""
    long_names = [v.long_name for v in CATALOGUE.values()]
    assert all(long_names) and len(set(long_names)) == len(long_names)
    assert all(v.units is None or v.units for v in CATALOGUE.values())


def test_the_log_ends_with_the_jobs_cpu_time(tmp_path):
    """The closing line gives the stage's wall and CPU time: a sleep is wall without CPU, a busy
    loop CPU (measured by the process, whatever the machine's load)."""
    import time

    from lgswfs.pipeline.runtime import DONE, logged

    log = tmp_path / "x.log"
    with logged(log, "t"):
        time.sleep(0.3)
        c0 = time.process_time()
        while time.process_time() - c0 < 0.2:
            pass
    wall, cpu, process = (float(x) for x in DONE.search(log.read_text()).groups())
    assert wall >= 0.5
    assert 0.2 <= cpu < wall
    assert process >= cpu


def test_the_scheduler_keeps_one_wake_up_pending():
    """However many passes ask for a re-evaluation, one timer is pending and it wakes the
    scheduler once (the patched method of :mod:`lgswfs.pipeline.scheduler`)."""
    import threading

    from lgswfs.pipeline.scheduler import one_pending_reevaluation, patch_scheduler

    class Scheduler:
        _open_jobs = threading.Semaphore(0)

    s = Scheduler()
    before = threading.active_count()
    for _ in range(50):
        one_pending_reevaluation(s, 0.2)
    assert threading.active_count() == before + 1
    assert s._open_jobs.acquire(timeout=5)
    assert not s._open_jobs.acquire(timeout=0.5)
    # the installed Snakemake has the method the fix replaces
    assert patch_scheduler()


def test_the_scheduler_holds_free_cores_for_the_highest_priority():
    """A 2-thread job of the highest priority waits while one core is free: the core is held
    for it (nothing is started) instead of going to a 1-thread job of lower priority; a job of
    that priority that fits, or no priority at all, starts as before. The patched selector is
    installed once, however often the Snakefile is read."""
    from types import SimpleNamespace

    from snakemake.scheduling.job_scheduler import JobScheduler

    from lgswfs.pipeline.scheduler import hold_for_priority, patch_scheduler

    def job(priority, cores):
        return SimpleNamespace(priority=priority, scheduler_resources={"_cores": cores})

    heavy, short = job(100, 2), job(0, 1)
    assert hold_for_priority([heavy, short], free_cores=1)
    assert not hold_for_priority([heavy, short], free_cores=2)
    assert not hold_for_priority([heavy, job(100, 1), short], free_cores=1)
    assert not hold_for_priority([job(0, 2), short], free_cores=1)
    assert not hold_for_priority([], free_cores=1)
    assert patch_scheduler() and patch_scheduler()
    selector = JobScheduler.job_selector
    assert selector._lgswfs_holds
    held = SimpleNamespace(resources={"_cores": 1})
    assert selector(held, [heavy, short]) == []
