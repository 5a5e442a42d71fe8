"""Test-only Lambda handlers and resource specs for the local runtime / ESM tests."""
