"""The project's Hydra config composed from Python (notebooks, tests, analysis), and config transforms."""

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from fpid.settings.location import CONFIG_DIR
from fpid.settings.renamed import renamed_key


def compose(experiment: str | None = "paper", overrides: list[str] | None = None) -> DictConfig:
    """conf/config.yaml plus +experiment=NAME (None for none) and overrides."""
    overrides = list(overrides or [])
    moved = renamed_key(overrides)
    if moved:
        raise ValueError(moved)
    if experiment is not None:
        overrides.insert(0, f"+experiment={experiment}")
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=overrides)


def group_option(group: str, name: str) -> DictConfig:
    """One config group's file as it stands (conf/GROUP/NAME.yaml), without composing the whole config."""
    return OmegaConf.load(CONFIG_DIR / group / f"{name}.yaml")


def nominal_config(cfg) -> DictConfig:
    """cfg without fitness.scenarios: the run's own condition only."""
    single = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg)
    single.fitness.scenarios = []
    return single
