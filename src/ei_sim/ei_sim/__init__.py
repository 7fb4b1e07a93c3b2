"""ei_sim package."""
