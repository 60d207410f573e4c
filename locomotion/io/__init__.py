"""File formats: BVH in and out."""
