"""What every layer stands on: typed errors, optional extras and the backend switch."""
