"""Object points: surface resampling, the model frame, FPS + kNN patches, the condition region."""
