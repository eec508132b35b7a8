from camera_gps.process import main

raise SystemExit(main())
