"""What users run: the command line (``cmd``), evaluation (``eval``), playback, sweeps and the unified-planning engine (``upf``). May import every layer below."""
