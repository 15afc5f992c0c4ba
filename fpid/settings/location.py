"""Where conf/ is: the checkout's top-level conf/ (through the link fpid/conf), or the copy inside a wheel."""

from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[1] / "conf"
