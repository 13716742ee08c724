"""File formats. BVH is the one motion pipelines share."""
