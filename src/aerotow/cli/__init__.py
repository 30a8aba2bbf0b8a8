"""Command-line interface (typer); wiring only, no physics here."""
