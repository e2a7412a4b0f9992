"""What every layer stands on: typed errors, optional extras, the backend switch and the
kernels' cache directory."""
