"""Compose the project's Hydra config from Python (notebooks, tests)."""

from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

from fpid.config import renamed_key

CONFIG_DIR = Path(__file__).resolve().parent.parent / "conf"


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
