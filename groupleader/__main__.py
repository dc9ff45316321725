from groupleader.cli import main

main()
