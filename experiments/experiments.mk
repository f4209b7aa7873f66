# Experiment targets. `make figures` runs what is missing or out of date, then `make paper`.
figures: $(STAMP)  ## regenerate every figure, data file and the report
	@echo "horde: no experiments are defined yet; nothing to build."

data: figures  ## alias: the data files are made together with the figures

paper: $(STAMP)  ## fill the report's numbers from data/results.json
	@echo "horde: no report yet; nothing to build."
