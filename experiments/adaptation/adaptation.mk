# Adaptation study (issue 11): data/adaptation/ and figures/adaptation.{pdf,png}
# (experiments/adaptation/). `make adaptation` reruns the study (α selection, then the report
# run) when the sources of its runs change, and redraws the figure when the data changes.
$(eval $(call experiment_rules,adaptation,adaptation))
adaptation: $(adaptation_FIGURE)  ## adaptation study (issue 11): data/adaptation/, figures/adaptation.*

# The issue's robustness bar: a rerun on another seed with 10 robots keeps the best new
# learner's speed-up after the change >= 3 (writes to a scratch folder, not data/).
.PHONY: adaptation-rerun-check
adaptation-rerun-check: $(STAMP)  ## rerun the adaptation study on seed 1, 10 robots; fail if speed-up < 3
	cd $(ROOT) && $(PY) -m experiments.adaptation.rerun_check
