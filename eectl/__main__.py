from eectl.cli import main

main()
