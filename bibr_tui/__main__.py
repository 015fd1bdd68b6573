from bibr_tui.cli import main

raise SystemExit(main())
