"""Validated scenario parameters: quantities with units, converted once to SI."""
