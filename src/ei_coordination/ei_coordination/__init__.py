"""ei_coordination package."""
