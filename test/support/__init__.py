"""Helpers shared by tests, imported as `support.<module>` (conftest puts test/ on sys.path)."""
