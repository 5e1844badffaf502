"""Native (C) FMUs of the three models: sources in src/, builder in build.py."""
