"""One module per subcommand; each defines add_subparser(subparsers)."""
