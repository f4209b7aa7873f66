# The time-to-stop demon on the real Critterbot log (experiments/critterbot/): data only.
CRITTERBOT_DATA := $(ROOT)/data/critterbot/results.json
CRITTERBOT_LOG := $(ROOT)/data/raw/critterbot/wandering-2010-10-05.crtrlog.gz
CRITTERBOT_SOURCES := $(wildcard $(ROOT)/horde/*.py $(ROOT)/horde/robot/*.py) $(ROOT)/experiments/paths.py \
  $(addprefix $(ROOT)/experiments/critterbot/,__init__.py __main__.py run.py)

$(CRITTERBOT_DATA): $(STAMP) $(CRITTERBOT_SOURCES) $(CRITTERBOT_LOG)
	$(PY) -m experiments.critterbot

.PHONY: critterbot
critterbot: $(CRITTERBOT_DATA)  ## the time-to-stop demon replayed on the real Critterbot log

FIGURE_TARGETS += critterbot
