"""Helpers shared by the tests (imported as ``helpers.<module>``; never import another test file)."""
