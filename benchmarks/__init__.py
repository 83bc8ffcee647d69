"""Speed and accuracy studies: scripts that print figures and draw charts (not timed tests)."""
