"""solvers layer of pneumo."""
