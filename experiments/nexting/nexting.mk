# Nexting on the real Critterbot log: a horde of sensors × timescales demons, one pass
# (experiments/nexting/).
NEXTING_DATA := $(ROOT)/data/nexting/results.json
NEXTING_FIG := $(ROOT)/figures/nexting_critterbot.png
NEXTING_SOURCES := $(addprefix $(ROOT)/experiments/nexting/,__init__.py __main__.py run.py) \
  $(ROOT)/experiments/paths.py $(ROOT)/experiments/common/files.py $(wildcard $(ROOT)/horde/*.py $(ROOT)/horde/robot/*.py)

$(NEXTING_DATA): $(NEXTING_SOURCES) | $(STAMP)
	cd $(ROOT) && $(PY) -m experiments.nexting

$(NEXTING_FIG): $(NEXTING_DATA) $(ROOT)/experiments/nexting/plot.py
	cd $(ROOT) && $(PY) -m experiments.nexting.plot

.PHONY: nexting
nexting: $(NEXTING_FIG)  ## nexting demons on the real Critterbot log (data/nexting, figure)
FIGURE_TARGETS += nexting
