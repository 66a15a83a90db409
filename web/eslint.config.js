// ESLint for the page's modules and their tests (npm run lint; make test's lint step).
import js from '@eslint/js';
import globals from 'globals';

export default [
  js.configs.recommended,
  {
    files: ['js/**/*.js'],
    languageOptions: {sourceType: 'module', globals: {...globals.browser, ROSLIB: 'readonly',
                                                       Chart: 'readonly'}},
  },
  {
    files: ['test/**/*.js', 'eslint.config.js'],
    languageOptions: {sourceType: 'module', globals: globals.node},
  },
  {
    rules: {'no-unused-vars': 'error', 'prefer-const': 'error', eqeqeq: 'error',
            'no-var': 'error'},
  },
];
