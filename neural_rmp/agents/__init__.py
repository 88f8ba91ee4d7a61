"""Agents turn observations into controls: the expert here; the learned heads later."""
