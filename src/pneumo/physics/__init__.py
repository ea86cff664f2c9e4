"""physics layer of pneumo."""
