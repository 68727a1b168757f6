"""NLP formulations built from the model: built once per robot shape, re-solved many times."""
