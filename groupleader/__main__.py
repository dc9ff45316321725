from groupleader.cli.main import main

main()
