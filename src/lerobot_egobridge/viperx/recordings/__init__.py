"""Real ViperX episodes (MCAP bags, ALOHA-style HDF5) -> the robot dataset, and sample recordings
in those formats. ``convert_recordings`` (in ``recordings.convert``) is what
``lerobot-egobridge convert-viperx`` runs."""
