from coordinator.process import main

raise SystemExit(main())
