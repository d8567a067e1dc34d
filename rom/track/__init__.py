"""The track: its structural model and its irregularities (FRA spectra, samples along the path)."""
