from drake_grasp.cli import main

raise SystemExit(main())
