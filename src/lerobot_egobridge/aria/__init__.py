"""Project Aria sessions -> the human dataset: RGB (VRS or video), MPS trajectory and hand tracking,
hand actions in the camera frame, and sample recordings in the real formats.

``convert_sessions`` (in ``aria.session``) is what ``lerobot-egobridge convert-aria`` runs.
"""
