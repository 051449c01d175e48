"""Output files: paths checked before the work, atomic writes that never leave a half-written file.

Below every other package that writes (the flight CLI, the benchmarks); it imports nothing of the project.
"""

from outputs.files import NAME_MAX_LENGTH, atomic_write_bytes, atomic_write_text, check_output_path, safe_name

__all__ = ["NAME_MAX_LENGTH", "atomic_write_bytes", "atomic_write_text", "check_output_path", "safe_name"]
