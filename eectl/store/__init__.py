"""Documents and files: reading robot files, writing output sets, the typed results, their schemas and the cache."""
