import sys

from eyehand.cli.inspect import main

sys.exit(main())
