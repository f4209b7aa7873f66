"""``python -m experiments.fig1``: run Fig. 1 and write data/fig1/ (``--help`` for the settings)."""

from experiments.common.cli import cli
from experiments.fig1.run import Fig1Settings, main

if __name__ == "__main__":
    main(cli(Fig1Settings, "experiments.fig1"))
