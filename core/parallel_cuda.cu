// CUDA device query (placeholder)
