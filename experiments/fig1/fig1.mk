# Fig. 1: the time-to-stop demon on wood, then suspended (experiments/fig1/), and its figure.
# `make fig1` reruns the experiment when the sources of its run change (not its tables or its
# plot: the report and the figure redraw from the data) and redraws when the data changes.
$(eval $(call experiment_rules,fig1,fig1_stopping_time))
fig1: $(fig1_FIGURE)  ## Fig. 1 data (data/fig1/) and figure (figures/fig1_stopping_time.*)
