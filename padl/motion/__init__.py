"""Motion clips, captioned datasets, importers and the motion library."""
