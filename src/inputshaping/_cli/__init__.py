"""Verbs of the command line that fill a module each; ``inputshaping.cli`` is the entry."""
