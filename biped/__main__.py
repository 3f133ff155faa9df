from biped.cli import main

raise SystemExit(main())
