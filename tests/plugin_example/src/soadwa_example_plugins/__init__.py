"""Example soadwa planner plugins (see the "Plugins" section of docs/guide.md)."""

__version__ = "0.1.0"
