"""Offline tools: closed-loop runs of the core, recordings, experiments and diagnosis."""
