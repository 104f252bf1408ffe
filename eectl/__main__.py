from eectl.cli import run

run()
