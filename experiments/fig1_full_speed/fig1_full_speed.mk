# Fig. 1 with the previous action in the demon's state (experiments/fig1_full_speed/): the time to
# stop from full speed. `make fig1_full_speed` reruns when its sources change, redraws when the
# data (or Fig. 1's, drawn for contrast) changes.
$(eval $(call experiment_rules,fig1_full_speed,fig1_full_speed,$(wildcard $(ROOT)/data/fig1/results.json)))
fig1_full_speed: $(fig1_full_speed_FIGURE)  ## Fig. 1 from full speed (data/fig1_full_speed/, figures/fig1_full_speed.*)
