from seeingeye.cli import main

raise SystemExit(main())
