"""regression tests."""
