# The experiments' make rules, plain: one line per experiment in EXPERIMENTS, one pattern rule
# for every run and one for every figure. Adding an experiment NAME (a package experiments/NAME/
# with `python -m experiments.NAME` writing data/NAME/results.json last, and, if it draws,
# `python -m experiments.NAME.plot` drawing its figures from that data) is one word below.
EXPERIMENTS := fig1 adaptation many_questions fig1_full_speed stopping_curve nexting critterbot curiosity \
  curiosity_introspective aliasing behaviour_regimes
# The experiments whose data are drawn by experiments/NAME/plot.py.
PLOTTED := $(filter-out critterbot,$(EXPERIMENTS))
FIGURE_TARGETS := $(EXPERIMENTS)

# What a run computes from: the library, the shared experiment code, the paths, and the
# experiment's own modules but its plot and its report tables (a change to those reruns nothing).
LIBRARY_SOURCES := $(shell find $(ROOT)/horde $(ROOT)/experiments/common -name '*.py' 2>/dev/null) \
  $(ROOT)/experiments/paths.py
.SECONDEXPANSION:
# Every file a rule makes is kept: make would otherwise delete an experiment's results.json as
# an "intermediate" of its figure stamp (two chained pattern rules) once the figures are drawn.
.SECONDARY:
$(ROOT)/data/%/results.json: $(STAMP) $(LIBRARY_SOURCES) \
  $$(filter-out $$(addprefix $(ROOT)/experiments/$$*/,plot.py tables.py),$$(wildcard $(ROOT)/experiments/$$*/*.py))
	cd $(ROOT) && $(PY) -m experiments.$*

# A figure stamp per plotted experiment: its plot draws every figure of the experiment from the
# data (figures/*.pdf and .png); the stamp lives beside the data so that `make clean` removes it.
$(ROOT)/data/%/figures.done: $(ROOT)/data/%/results.json $(ROOT)/experiments/%/plot.py \
  $(ROOT)/experiments/plotting.py $(STAMP)
	cd $(ROOT) && $(PY) -m experiments.$*.plot
	touch $@

# The exceptions, as extra prerequisites: the Critterbot replay reads the vendored log.
$(ROOT)/data/critterbot/results.json: $(ROOT)/data/raw/critterbot/wandering-2010-10-05.crtrlog.gz

.PHONY: $(EXPERIMENTS) adaptation-rerun-check adaptation-hunt $(LONG_STUDIES:%=%_study)
$(PLOTTED): %: $(ROOT)/data/%/figures.done
critterbot: $(ROOT)/data/critterbot/results.json
fig1:  ## Fig. 1 data (data/fig1/) and figure (figures/fig1_stopping_time.*)
fig1_full_speed:  ## Fig. 1 from full speed's figure from data/fig1_full_speed/ (make fig1_full_speed_study reruns it)
stopping_curve:  ## the stopping-time curves' figure from data/stopping_curve/ (make stopping_curve_study reruns it)
curiosity:  ## the curiosity study's figures from data/curiosity/ (make curiosity_study reruns it)
curiosity_introspective:  ## introspective curiosity's figure from data/curiosity_introspective/ (make curiosity_introspective_study reruns it)
adaptation:  ## the adaptation study's figures from data/adaptation/ (make adaptation_study reruns it)
many_questions:  ## many questions' figures from data/many_questions/ (make many_questions_study reruns it)
nexting:  ## nexting demons on the real Critterbot log (data/nexting/, figures/nexting_critterbot.*)
critterbot:  ## the time-to-stop demon replayed on each wheel of the real Critterbot log
behaviour_regimes:  ## the many questions at behaviour epsilon 0.2 to 0.002, every learner: its figure from data/behaviour_regimes/ (make behaviour_regimes_study reruns it)
aliasing:  ## why a bounded-trace demon drifts on the seed's 16 states: its figure from data/aliasing/ (make aliasing_study reruns it)

adaptation-rerun-check: $(STAMP)  ## rerun the adaptation study on another seed, 10 robots
	cd $(ROOT) && $(PY) -m experiments.adaptation.rerun_check

adaptation-hunt: $(STAMP)  ## autostep_tuned on 200 robots of hunt seeds 2000, 2001 (about 5 minutes)
	cd $(ROOT) && $(PY) -m experiments.adaptation.hunt

# The experiments are independent single-core runs that each write only their own data/<name>/
# and figures, so they run side by side, one per core (FIGURE_JOBS=1 runs them one at a time).
FIGURE_JOBS ?= $(shell nproc 2>/dev/null || echo 1)

# First every numba kernel is compiled once into numba's on-disk cache (experiments.common.kernels),
# so that the experiments side by side load it instead of each compiling them all again.
figures: $(STAMP)  ## regenerate every figure, data file and the report (one experiment per core)
	cd $(ROOT) && $(PY) -m experiments.common.kernels > /dev/null
	$(MAKE) --no-print-directory -j$(FIGURE_JOBS) $(EXPERIMENTS) && $(MAKE) --no-print-directory paper

data: figures  ## alias: the data files are made together with the figures

paper: $(STAMP)  ## fill the report's numbers from data/results.json (paper/report.md)
	cd $(ROOT) && $(PY) -m experiments.report

# The curiosity study (17 sweeps of 30 robots, about 15 CPU-minutes on this 2-core machine) is a
# long study with its own target, as the soak is: `make figures` draws its figures from the
# committed data/curiosity/ (which `make clean` keeps), `make curiosity_study` reruns it from
# scratch, and CI runs it and checks that it reproduces the committed data byte for byte.
CURIOSITY_RUNS_STAMP := $(ROOT)/data/curiosity/runs/.sources
$(ROOT)/data/curiosity/results.json:
	@test -f $@ || { echo "$@ is missing: make curiosity_study reruns the study"; exit 1; }

.PHONY: curiosity_study
curiosity_study: $(CURIOSITY_RUNS_STAMP)  ## rerun the curiosity study (minutes), then its figures
	cd $(ROOT) && $(PY) -m experiments.curiosity
	cd $(ROOT) && $(PY) -m experiments.curiosity.plot
	touch $(ROOT)/data/curiosity/figures.done

# Curiosity from introspective learners (issue 22: every alternation and every reward × behaviour
# × scale factor on 10 selection robots, then every reward × behaviour × setting on 30 reported
# robots, about 40 minutes on 2 cores) is a long study that CI does not rerun, as the soak: `make
# figures` draws its figure from the committed data/curiosity_introspective/ (which `make clean`
# keeps, run files and all), and `make curiosity_introspective_study` reruns it from scratch. Its
# metadata records the commit it ran at.
$(ROOT)/data/curiosity_introspective/results.json:
	@test -f $@ || { echo "$@ is missing: make curiosity_introspective_study reruns it"; exit 1; }

.PHONY: curiosity_introspective_study
curiosity_introspective_study: $(STAMP)  ## rerun introspective curiosity from scratch (about 40 minutes on 2 cores), then its figure
	rm -rf $(ROOT)/data/curiosity_introspective/runs
	cd $(ROOT) && $(PY) -m experiments.curiosity_introspective
	cd $(ROOT) && $(PY) -m experiments.curiosity_introspective.plot
	touch $(ROOT)/data/curiosity_introspective/figures.done

# The behaviour regimes (issue 19: the many questions at four behaviour ε, six learners, ten
# reported seeds and a selection seed each, their ceilings and a longer arm, about 90 minutes on
# 2 cores) are a long study that CI does not rerun, as the introspective study: `make figures`
# draws its figure from the committed data/behaviour_regimes/ (which `make clean` keeps, run
# files and all), and `make behaviour_regimes_study` reruns it from scratch. Its metadata
# records the commit it ran at.
$(ROOT)/data/behaviour_regimes/results.json:
	@test -f $@ || { echo "$@ is missing: make behaviour_regimes_study reruns it"; exit 1; }

.PHONY: behaviour_regimes_study
behaviour_regimes_study: $(STAMP)  ## rerun the behaviour regimes from scratch (about 90 minutes on 2 cores), then its figure
	rm -rf $(ROOT)/data/behaviour_regimes/runs
	cd $(ROOT) && $(PY) -m experiments.behaviour_regimes
	cd $(ROOT) && $(PY) -m experiments.behaviour_regimes.plot
	touch $(ROOT)/data/behaviour_regimes/figures.done

# The adaptation study, many questions, Fig. 1 from full speed, the stopping-time curves and the
# aliasing study are long studies too (minutes of CPU each: most choose their settings on
# selection seeds first; the aliasing study runs 2·10⁶ steps of the soak's stream):
# `make figures` draws their figures from the committed data/<name>/ (which `make clean` keeps),
# `make <name>_study` reruns one, and CI reruns them all from scratch and checks that they
# reproduce the committed data byte for byte. Keeping them out of `make figures` keeps it well
# inside its 10-minute budget on two cores, even on a machine 1.6 times slower than ours.
LONG_STUDIES := adaptation many_questions fig1_full_speed stopping_curve aliasing
$(LONG_STUDIES:%=$(ROOT)/data/%/results.json):
	@test -f $@ || { echo "$@ is missing: make $(notdir $(@D))_study reruns the study"; exit 1; }

.PHONY: long_studies print-long-studies
print-long-studies:  # for .ci/run: the long studies' names
	@echo $(LONG_STUDIES)
long_studies: $(LONG_STUDIES:%=%_study)  ## rerun adaptation_study, many_questions_study, fig1_full_speed_study, stopping_curve_study and aliasing_study (minutes each; make -j2 runs two at once)

$(LONG_STUDIES:%=%_study): %_study: $(STAMP)  ## rerun the study (minutes), then its figures
	cd $(ROOT) && $(PY) -m experiments.$*
	cd $(ROOT) && $(PY) -m experiments.$*.plot
	touch $(ROOT)/data/$*/figures.done

# The sweep reuses the run files of the same settings (horde.sweep), so that a stopped study
# resumes; a change to what a run computes voids them all.
$(CURIOSITY_RUNS_STAMP): $(STAMP) $(LIBRARY_SOURCES) $(filter-out %/plot.py %/tables.py %/analysis.py \
  %/__main__.py,$(wildcard $(ROOT)/experiments/curiosity/*.py))
	rm -rf $(ROOT)/data/curiosity/runs
	mkdir -p $(ROOT)/data/curiosity/runs
	touch $@
