"""physics tests."""
