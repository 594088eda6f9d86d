"""adt_synthesis."""
