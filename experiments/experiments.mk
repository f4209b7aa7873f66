# Experiment targets. Each experiment owns a fragment experiments/<name>/<name>.mk that defines the
# target `<name>` (and adds it to FIGURE_TARGETS); `make figures` runs them all, then the report.
FIGURE_TARGETS :=

# The sources every experiment's run depends on: the library, the shared experiment code and the
# repository's paths.
EXPERIMENT_RUN_SOURCES := $(wildcard $(ROOT)/horde/*.py $(ROOT)/horde/robot/*.py) $(wildcard $(ROOT)/experiments/common/*.py) \
  $(ROOT)/experiments/paths.py

# $(eval $(call experiment_rules,NAME,FIGURE,MORE_FIGURE_PREREQUISITES)): the rules of an
# experiment experiments/NAME/ that writes data/NAME/ (results.json last) and draws
# figures/FIGURE.{pdf,png} from that data with experiments/NAME/plot.py. The run is redone when
# its sources change: EXPERIMENT_RUN_SOURCES and every module of experiments/NAME/ but its plot,
# its tables and its checks (a change to those reruns nothing); the figure is redrawn when the
# data, the plot or experiments/plotting.py change. It defines NAME_DATA and NAME_FIGURE, adds
# NAME to FIGURE_TARGETS and declares NAME phony; the fragment writes the target `NAME:
# $(NAME_FIGURE)  ## ...` itself, so that `make help` lists it.
define experiment_rules
$(1)_DATA := $(ROOT)/data/$(1)/results.json
$(1)_FIGURE := $(ROOT)/figures/$(2).pdf

$$($(1)_DATA): $(STAMP) $(EXPERIMENT_RUN_SOURCES) \
  $(filter-out %/plot.py %/tables.py %_check.py,$(wildcard $(ROOT)/experiments/$(1)/*.py))
	cd $(ROOT) && $(PY) -m experiments.$(1)

$$($(1)_FIGURE): $$($(1)_DATA) $(ROOT)/experiments/$(1)/plot.py $(ROOT)/experiments/plotting.py \
  $(STAMP) $(3)
	cd $(ROOT) && $(PY) -m experiments.$(1).plot

.PHONY: $(1)
FIGURE_TARGETS += $(1)
endef

-include $(ROOT)/experiments/fig1/fig1.mk
-include $(ROOT)/experiments/curiosity/curiosity.mk
-include $(ROOT)/experiments/nexting/nexting.mk
-include $(ROOT)/experiments/critterbot/critterbot.mk
-include $(ROOT)/experiments/many_questions/many_questions.mk
-include $(ROOT)/experiments/adaptation/adaptation.mk
-include $(ROOT)/experiments/fig1_full_speed/fig1_full_speed.mk
-include $(ROOT)/experiments/stopping_curve/stopping_curve.mk

# The experiments are independent single-core runs that each write only their own data/<name>/
# and figures, so they run side by side, one per core (FIGURE_JOBS=1 runs them one at a time).
FIGURE_JOBS ?= $(shell nproc 2>/dev/null || echo 1)

figures: $(STAMP)  ## regenerate every figure, data file and the report (one experiment per core)
	@if [ -z "$(strip $(FIGURE_TARGETS))" ]; then echo "horde: no experiments are defined yet; nothing to build."; \
	else $(MAKE) --no-print-directory -j$(FIGURE_JOBS) $(FIGURE_TARGETS) && $(MAKE) --no-print-directory paper; fi

data: figures  ## alias: the data files are made together with the figures

paper: $(STAMP)  ## fill the report's numbers from data/results.json (paper/report.md)
	@if [ -f $(ROOT)/paper/report.md.in ]; then cd $(ROOT) && $(PY) -m experiments.report; \
	else echo "horde: no report template yet; nothing to build."; fi
