from emodel.cli import run

run()
