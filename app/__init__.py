"""Origami Studio application layer: the viser studio, the REST API, jobs, devices, CLI."""
