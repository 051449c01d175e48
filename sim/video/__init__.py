"""The flight video: cameras, the map panel, frames, the render and encoder processes, replay."""
