from absorber_opt.cli import run

run()
