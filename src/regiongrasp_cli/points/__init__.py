"""Object points: surface resampling, the model frame, FPS + kNN patches, the condition region
(`region`), and the region as a coloured point cloud (`region_cloud`, `regiongrasp region`)."""
