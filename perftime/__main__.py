from perftime.cli import main

raise SystemExit(main())
