"""io layer of pneumo."""
