from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def default_config() -> dict:
    """The merged default configuration as Snakemake would see it (plain dict)."""
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


@pytest.fixture()
def one_torch_thread():
    """One torch thread for the test: multi-threaded sparse scatter kernels stall on a busy 2-core machine."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist's hook reads the group markers
def pytest_collection_modifyitems(items):
    """Work units for pytest-xdist's ``--dist loadgroup`` (pyproject.toml): the tests of the shared finished run
    form one unit (the run is made once per session), every other module is a unit of its own (its module-scoped
    fixtures are built once). The shared run comes first and the other end-to-end (``workflow``) modules next, so
    the longest pieces of work start while the short unit tests fill the other worker."""
    def shares_the_run(item) -> bool:
        return "finished_workflow" in getattr(item, "fixturenames", ())

    for item in items:
        item.add_marker(pytest.mark.xdist_group("finished_workflow" if shares_the_run(item) else item.module.__name__))
    items.sort(key=lambda item: (not shares_the_run(item), item.get_closest_marker("workflow") is None))

