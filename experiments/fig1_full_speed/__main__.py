"""``python -m experiments.fig1_full_speed`` (``--help`` for the settings)."""

from experiments.common.cli import cli
from experiments.fig1_full_speed.run import FullSpeedSettings, main

if __name__ == "__main__":
    main(cli(FullSpeedSettings, "experiments.fig1_full_speed"))
