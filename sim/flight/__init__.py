"""The flight loop and its books: the builder (Mission), Flight, the monitor, the log and the result."""
