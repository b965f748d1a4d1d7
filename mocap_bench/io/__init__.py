"""Writers and readers of the contract files (DESIGN.md §3) and export formats."""
