"""The project's tests: one folder per room of the package, project-wide checks at the top."""
