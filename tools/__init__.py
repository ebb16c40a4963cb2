"""Developer tools that are not shipped: packaging the Blender extension."""
