# The stopping-time curve T(v) over tile codes of the reading (experiments/stopping_curve/).
$(eval $(call experiment_rules,stopping_curve,stopping_curve))
stopping_curve: $(stopping_curve_FIGURE)  ## stopping-time curves T(v) (data/stopping_curve/, figures/stopping_curve.*)
