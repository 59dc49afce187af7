"""Example soadwa planner plugins (see the README's "Plugins" section)."""

__version__ = "0.1.0"
