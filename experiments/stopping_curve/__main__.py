"""``python -m experiments.stopping_curve`` (``--help`` for the settings)."""

from experiments.common.cli import cli
from experiments.stopping_curve.run import StoppingCurveSettings, main

if __name__ == "__main__":
    main(cli(StoppingCurveSettings, "experiments.stopping_curve"))
