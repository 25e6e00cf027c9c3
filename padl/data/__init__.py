"""Built-in data shipped with padl (small, attributed)."""
