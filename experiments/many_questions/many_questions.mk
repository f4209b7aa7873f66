# Many questions on the wheel (experiments/many_questions): a horde of >= 200 GVFs learned from
# one stream, wood then suspended, judged against the simulator's ground truth.
MANY_QUESTIONS_DATA := $(ROOT)/data/many_questions/results.json
MANY_QUESTIONS_FIGURE := $(ROOT)/figures/many_questions.png
# a change to the table or the plot reruns no experiment (the report and figure redraw from data)
MANY_QUESTIONS_SOURCES := $(wildcard $(ROOT)/horde/*.py $(ROOT)/horde/robot/*.py) $(wildcard $(ROOT)/experiments/common/*.py) \
  $(addprefix $(ROOT)/experiments/many_questions/,__init__.py __main__.py settings.py questions.py \
  analysis.py run.py) $(ROOT)/experiments/paths.py

$(MANY_QUESTIONS_DATA): $(STAMP) $(MANY_QUESTIONS_SOURCES)
	cd $(ROOT) && $(PY) -m experiments.many_questions

$(MANY_QUESTIONS_FIGURE): $(MANY_QUESTIONS_DATA) $(ROOT)/experiments/many_questions/plot.py
	cd $(ROOT) && $(PY) -m experiments.many_questions.plot

.PHONY: many_questions
many_questions: $(MANY_QUESTIONS_FIGURE)  ## many questions on the wheel (data/many_questions/, figures/many_questions.*)

FIGURE_TARGETS += many_questions
