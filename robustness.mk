# Robustness targets (issue 13): a long fuzz of the public API, and the soak. Neither is part
# of `make test` (which runs the fuzz tests with a few examples each).
.PHONY: fuzz soak

fuzz: $(STAMP)  ## the fuzz tests with many examples each (HORDE_HYPOTHESIS_PROFILE=fuzz, minutes)
	cd $(ROOT) && HORDE_HYPOTHESIS_PROFILE=fuzz $(PY) -m pytest -q -m fuzz -p no:cacheprovider tests

soak: $(STAMP)  ## 10^7 steps of the Fig. 1 stream and 10^6 of a 1000-demon horde, gradient Retrace (--learner); data/soak/, paper/soak.md
	cd $(ROOT) && $(PY) -m experiments.soak
