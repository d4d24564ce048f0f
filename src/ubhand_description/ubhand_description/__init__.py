"""UB Hand 3 and DLR joint descriptions (thesis chapters 2 and 5)."""
