import sys

from eyehand.cli.main import main

sys.exit(main())
