from roadest_can.cli import main

raise SystemExit(main())
