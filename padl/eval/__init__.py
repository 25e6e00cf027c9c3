"""The paper's measurements: dataset coverage, skill interpolation, command accuracy, and the report."""
