# Curiosity study (issue 5): data/curiosity/, figures/curiosity_headline.{pdf,png} and
# figures/curiosity_convergence.{pdf,png} (experiments/curiosity/).
# The sweep is resumable: run files in data/curiosity/runs/ are kept, so an interrupted `make`
# redoes only the missing runs. A change to the sources that define a run clears them first
# (runs/.sources records when they were last cleared), so no stale run is reused.
CURIOSITY_DATA := $(ROOT)/data/curiosity/results.json
CURIOSITY_FIGURE := $(ROOT)/figures/curiosity_convergence.pdf
CURIOSITY_RUN_SOURCES := \
  $(addprefix $(ROOT)/experiments/curiosity/,behaviours.py settings.py run.py) \
  $(ROOT)/experiments/common/stream.py $(ROOT)/experiments/common/settings.py \
  $(ROOT)/experiments/common/stats.py $(ROOT)/horde/encoding.py $(ROOT)/horde/truth.py \
  $(ROOT)/horde/behaviours.py $(ROOT)/horde/stopping.py $(ROOT)/horde/gq.py \
  $(ROOT)/horde/_gq_kernels.py $(ROOT)/horde/wheel.py $(ROOT)/horde/_wheel_kernels.py \
  $(ROOT)/horde/sparse.py $(ROOT)/horde/sweep.py $(ROOT)/horde/_learner_base.py \
  $(ROOT)/horde/_checks.py $(ROOT)/horde/state_checkpoint.py \
  $(addprefix $(ROOT)/experiments/common/,stream_hooks.py stream_checkpoint.py)

.PHONY: curiosity
curiosity: $(CURIOSITY_DATA) $(CURIOSITY_FIGURE)  ## curiosity study: data/curiosity/ and its figure

CURIOSITY_RUNS_STAMP := $(ROOT)/data/curiosity/runs/.sources

$(CURIOSITY_RUNS_STAMP): $(CURIOSITY_RUN_SOURCES)
	rm -rf $(ROOT)/data/curiosity/runs
	mkdir -p $(ROOT)/data/curiosity/runs
	touch $@

# The summaries and tests are recomputed from the kept run files when their code changes.
CURIOSITY_SUMMARY_SOURCES := $(addprefix $(ROOT)/experiments/curiosity/,__main__.py \
  analysis.py study.py) $(ROOT)/experiments/common/files.py

$(CURIOSITY_DATA): $(CURIOSITY_RUNS_STAMP) $(CURIOSITY_SUMMARY_SOURCES) $(STAMP)
	cd $(ROOT) && $(PY) -m experiments.curiosity

$(CURIOSITY_FIGURE): $(CURIOSITY_DATA) $(ROOT)/experiments/curiosity/plot.py $(STAMP)
	cd $(ROOT) && $(PY) -m experiments.curiosity.plot
	@test -s $(CURIOSITY_FIGURE) && test -s $(ROOT)/figures/curiosity_headline.png

FIGURE_TARGETS += curiosity
