"""results layer of pneumo."""
