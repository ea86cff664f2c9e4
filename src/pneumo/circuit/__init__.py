"""circuit layer of pneumo."""
