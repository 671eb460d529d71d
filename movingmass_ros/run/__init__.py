"""Running the simulated graph here: processes, run files, the observer that computes the metrics."""
