"""The sweeper's caching config loader gives every job exactly the config Hydra composes for it."""

import pytest
from hydra import initialize_config_dir
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra.core.global_hydra import GlobalHydra
from hydra.types import RunMode
from omegaconf import OmegaConf

from fpid.app import sweep_compose
from fpid.app.sweep_compose import CachingConfigLoader
from fpid.settings.location import CONFIG_DIR

JOBS = [
    *[["+experiment=paper", f"seed={seed}", "fitness.weights.itae=2.0", "figures=false"] for seed in range(3)],
    ["+experiment=paper", "seed=7", "fitness.weights.itae=0.5", "figures=true"],  # every value differs
    ["+experiment=paper", "seed=1", "optimizer=de"],  # another group: composed by Hydra
    ["+experiment=paper", "seed=2", "optimizer=de"],
    ["+experiment=robust", "seed=3", "controller.prefilter=0.5"],
    ["+experiment=robust", "seed=4", "controller.prefilter=null"],
    ["+experiment=paper", "seed=5", "fitness.weights={itae:3.0}"],  # a dict merges: composed by Hydra
    ["+experiment=paper", "seed=6", "+tag=one"],  # an added key: composed by Hydra
    ["+experiment=paper", "seed=8", "+tag=two"],
    ["+experiment=paper", "seed='9'", "fitness.weights.itae=2.0", "figures=false"],  # a string seed, as typed
]


@pytest.fixture
def master():
    """The sweep's master config and Hydra's own loader, as `python -m fpid.run -m` has them."""
    sweep_compose._COMPOSED.clear()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        config = loader.load_configuration("config", ["hydra.sweep.dir=/tmp/fpid-sweep"], RunMode.MULTIRUN)
        yield loader, config
    sweep_compose._COMPOSED.clear()


def test_every_job_equals_hydras_composition(master, monkeypatch):
    hydra_loader, config = master
    composed = []
    original = ConfigLoaderImpl.load_sweep_config
    monkeypatch.setattr(ConfigLoaderImpl, "load_sweep_config",
                        lambda self, *arguments: composed.append(1) or original(self, *arguments))
    caching = CachingConfigLoader(hydra_loader.config_search_path)
    ours = [OmegaConf.to_container(caching.load_sweep_config(config, job)) for job in JOBS]
    served = len(JOBS) - len(composed)
    monkeypatch.undo()
    for job, mine in zip(JOBS, ours, strict=True):
        assert mine == OmegaConf.to_container(hydra_loader.load_sweep_config(config, job)), job
    assert served == 6  # seeds 1, 2, 7 and '9', de seed 2, robust seed 4


def test_a_cached_config_is_not_shared(master):
    hydra_loader, config = master
    caching = CachingConfigLoader(hydra_loader.config_search_path)
    first = caching.load_sweep_config(config, JOBS[0])
    first.seed = 123  # the launcher writes job.num and job.id into what it gets
    second = caching.load_sweep_config(config, JOBS[1])
    assert second.seed == 1 and caching.load_sweep_config(config, JOBS[0]).seed == 0
