"""A plugin module that cannot be imported (for the tests of soadwa's error messages)."""

raise ImportError("this plugin needs the package 'not_installed_anywhere'")
